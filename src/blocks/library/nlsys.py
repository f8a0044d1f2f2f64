"""Any python-control input/output system (``control.nlsys``) as a block."""
from __future__ import annotations

import numbers

import numpy as np

from ..core import Block, Param
from ..core.engines import AtTime
from ..core.params import PER_ROW_KEY, PerRow, row_array, row_items, row_values
from .math import copy_kernel


class NonlinearSystem(Block):
    """A ``control.NonlinearIOSystem`` (``control.nlsys``) as a block.

    Continuous (``dt = 0``): its states are continuous states of the diagram, ẋ = updfcn(t, x,
    u, params), integrated by the diagram's solver; y = outfcn(t, x, u, params) (y = x
    without an outfcn) is re-evaluated wherever the solver needs it. Discrete (``dt > 0``, a
    whole number n of the block's sample times; ``dt = True``: n = 1): x[k+n] = updfcn(t, x,
    u, params) at every n-th tick, y computed at those ticks and held in between.

    Ports ``u`` and ``y`` carry the system's inputs and outputs in its order (their names
    are in the ports' documentation). ``params`` overrides the system's own parameters; a
    numeric one may be given per batch row (``{per_row: [...]}`` or a :class:`PerRow`). The
    system's functions are called once per batch row with (nstates,) and (ninputs,) vectors,
    as python-control calls them. Python API only (a YAML file names it through a type
    registered with a system).
    """

    summary = "python-control nonlinear I/O system (control.nlsys), continuous or discrete"
    sys = Param(kind="object", doc="control.NonlinearIOSystem (control.nlsys)")
    params = Param(None, kind="object", optional=True,
                   doc="the system's parameters to override: name -> value (a number may be "
                       "{per_row: [...]}, one per batch row)")
    x0 = Param(0.0, kind="array", ndim=(0, 1), per_row=True, doc="initial state")
    feedthrough = Param(True, kind="bool",
                        doc="whether y reads u at the same instant (false: outfcn ignores u; "
                            "always false without an outfcn)")

    def setup(self):
        import control

        system = self.sys
        if not isinstance(system, control.NonlinearIOSystem):
            raise self.param_error("sys", f"expected a control.NonlinearIOSystem (control.nlsys), "
                                   f"got {type(system).__name__}")
        self._params = self._checked_params(system)
        n_x, n_in, n_out = system.nstates, system.ninputs, system.noutputs
        labels = lambda names: ", ".join(names)  # noqa: E731
        self.add_input("u", n_in, doc=f"the system's inputs: {labels(system.input_labels)}")
        reads_u = self.feedthrough and system.outfcn is not None
        self.add_output("y", n_out, depends_on=("u",) if reads_u else (),
                        doc=f"the system's outputs: {labels(system.output_labels)}")
        for x0 in row_items(self.x0):
            if np.ndim(x0) == 1 and np.size(x0) != n_x:
                raise self.param_error("x0", f"has {np.size(x0)} values but the system has {n_x} states")
        self._x0 = row_array(self, "x0")
        self.continuous = system.isctime(strict=True)
        state_doc = f"the system's states: {labels(system.state_labels)}"
        if self.continuous:
            self.add_continuous_state("x", n_x, doc=state_doc)
            self._rate = 1
            return
        self.add_state("x", n_x, doc=state_doc)
        self._rate = self._ticks_per_sample(system.dt)
        if self._rate > 1:
            self.add_state("phase", 1, doc="ticks since the system's last sample, modulo its rate")

    def _ticks_per_sample(self, dt) -> int:
        if dt is True or self.sample_time is None:
            return 1
        n = dt / self.sample_time
        if n < 1 - 1e-9 or abs(n - round(n)) > 1e-9 * n:
            raise self.param_error("sys", f"the system's sample time {dt:g} s is not a whole "
                                   f"number of the block's sample time {self.sample_time:g} s")
        return int(round(n))

    def _checked_params(self, system) -> dict:
        given = self.params or {}
        if not isinstance(given, dict):
            raise self.param_error("params", f"must be a mapping name -> value, got "
                                   f"{type(given).__name__}")
        out = {}
        for name, value in given.items():
            if name not in system.params:
                known = ", ".join(system.params) or "none"
                raise self.param_error("params", f"the system has no parameter '{name}'; its "
                                       f"parameters: {known}")
            if isinstance(value, dict) and set(value) == {PER_ROW_KEY}:
                value = PerRow(value[PER_ROW_KEY])
            if isinstance(value, PerRow) and not all(isinstance(v, numbers.Real) for v in value):
                raise self.param_error("params", f"'{name}' per row takes numbers only")
            out[name] = value
        return out

    # ------------------------------------------------------------------ run time
    def check_batch(self, batch: int) -> None:
        super().check_batch(batch)
        for name, value in self._params.items():
            if isinstance(value, PerRow) and len(value) != batch:
                raise self.param_error("params", f"'{name}' has {len(value)} values per row "
                                       f"but the batch is {batch}")

    def init(self, ctx):
        base = dict(self.sys.params)
        columns = {k: row_values(v, ctx.batch) for k, v in self._params.items()}
        ctx._row_params = [{**base, **{k: columns[k][r] for k in columns}}
                           for r in range(ctx.batch)]

    def reset(self, ctx):
        ctx.x[...] = self._x0
        if self._rate > 1:
            ctx.phase[...] = 0.0

    def _output(self, t, ctx):
        out = self.sys.outfcn
        if ctx.batch == 1:  # the common case without the loop's frame
            ctx.y[0] = ctx.x[0] if out is None else _vector(out(t, ctx.x[0], ctx.u[0],
                                                                ctx._row_params[0]))
            return
        for r, params in enumerate(ctx._row_params):
            ctx.y[r] = ctx.x[r] if out is None else _vector(out(t, ctx.x[r], ctx.u[r], params))

    def outputs(self, t, ctx):
        if self._rate == 1 or ctx.phase[0, 0] == 0.0:
            self._output(t, ctx)

    def derivatives(self, t, ctx, dx):
        f = self.sys.updfcn
        for r, params in enumerate(ctx._row_params):
            dx.x[r] = _vector(f(t, ctx.x[r], ctx.u[r], params))

    # the fast paths call the system's functions as python-control does, with each row's
    # views made once (not per call) and the value written without an intermediate array
    def kernels(self, ctx):
        if self._rate != 1:
            return None, None
        if self.sys.outfcn is None:
            return [copy_kernel(ctx.y, ctx.x)], None
        return AtTime(_rows_writer(self.sys.outfcn, ctx.y, ctx, ctx._row_params)), None

    def derivative_kernels(self, ctx, dx):
        return AtTime(_rows_writer(self.sys.updfcn, dx.x, ctx, ctx._row_params))

    def update(self, t, ctx):
        if self._rate > 1 and ctx.phase[0, 0] != 0.0:
            ctx.phase[...] = (ctx.phase + 1.0) % self._rate
            return
        f = self.sys.updfcn
        new = [_vector(f(t, ctx.x[r], ctx.u[r], p)) for r, p in enumerate(ctx._row_params)]
        ctx.x[...] = new
        if self._rate > 1:
            ctx.phase[...] = 1.0 % self._rate


def _rows_writer(fn, dst: np.ndarray, ctx, row_params):
    """``write(t)``: dst[r] = fn(t, x[r], u[r], params[r]) for every batch row r, as
    :func:`_vector` reads the value (a list, a 1-D or a column array)."""
    rows = [(dst[r], ctx.x[r], ctx.u[r], params) for r, params in enumerate(row_params)]
    if len(rows) == 1:
        (out, x, u, params), = rows

        def write(t):
            value = fn(t, x, u, params)
            try:  # a list or a 1-D array: numpy converts it while copying
                out[...] = value
            except ValueError:  # a column array
                out[...] = _vector(value)
        return write

    def write_rows(t):
        for out, x, u, params in rows:
            value = fn(t, x, u, params)
            try:
                out[...] = value
            except ValueError:
                out[...] = _vector(value)
    return write_rows


def _vector(value) -> np.ndarray:
    """What a python-control system function returns (a list, a 1-D or a column array) as a
    1-D float array."""
    return np.asarray(value, dtype=float).reshape(-1)
