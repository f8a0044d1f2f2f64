"""The paper's experiments: the runs, sweeps, tables and figures of ``blocks reproduce``."""
