"""The paper's error measures over recorded results (Table 1-2 footnotes)."""
from __future__ import annotations

import numpy as np

from blocks.core.results import Results


def tracking_metrics(results: Results, first: int, last: int, *, batch: int | None = None,
                     q_d="traj.q_d", q="plant.q", qd_d="traj.qd_d", qd="plant.qd",
                     x_d="traj.x_d", x="wrist.x") -> dict:
    """E_p = Σ‖q_d − q‖² (rad²), E_v = Σ‖q̇_d − q̇‖² (rad²/s²), E_c = Σ‖x_d − x‖² (m²) over
    samples first … last inclusive (the circle's second period at T = 5 ms: 800 … 1599).

    Returns a dict of floats for batch row ``batch``, or with ``batch=None`` a dict of lists
    of floats, one per batch row (also for a batch of one). Raises ValueError if the results
    stop before ``last``."""
    if len(results) <= last:
        raise ValueError(f"results have {len(results)} samples; the window ends at sample {last}")
    window = slice(first, last + 1)

    def total(a, b):
        diff = results[a][window] - results[b][window]
        per_row = np.einsum("kbi,kbi->b", diff, diff)
        return per_row.tolist() if batch is None else float(per_row[batch])

    out = {"Ep": total(q_d, q), "Ev": total(qd_d, qd)}
    if x_d in results and x in results:
        out["Ec"] = total(x_d, x)
    return out
