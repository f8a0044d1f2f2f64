"""C of the NN prefilter's tick for the compiled engine (:class:`blocks.jung_hsia.nn.NNPrefilter`).

It computes what ``NNPrefilter.outputs`` and ``update`` compute with numpy (eq. 16-18:
the output error under the linear plant model with diagonal gains, back-propagation through
the previous forward pass, the momentum step, the forward pass), row by row, in the order
numpy sums, so the two agree to round-off.  The numpy code stays the reference; the engine
tests check one against the other over whole runs.  ``NNRows`` is mirrored by
:class:`blocks.jung_hsia.compiled.engine._NNRows`, compared field by field when the library loads
(:mod:`blocks.codegen.layout`).

Where numpy's outputs write the stepped weights and momenta into scratch for the update to
copy (four arrays of the weights' size, written and read back every tick), the C outputs
form each stepped weight where the forward pass uses it and keep only the errors g and δ
(15 numbers a row); the update recomputes the same step in place.  Measured on the paper's
network at batch 250 in a C harness (2-core shared machine, min of 7): a learning tick
(outputs + update) 0.78-0.80 -> 0.70-0.75 µs per row, a tick without learning 0.42 -> 0.27;
libm's tanh (expm1-based) is about 30 % of what is left.  In the simulator's loop the NN's
data comes from L3 each tick (the plant runs in between), which roughly doubles the outputs'
cost, and there the change is within the machine's noise.

The hidden layer's tanh is the C's own (``nn_tanh_many``, within 2 ulp; libm's for the rare
tiny, huge and non-finite arguments), evaluated for all hidden units of a row at once without
branches, so that the compiler does two per SSE2 instruction: libm's expm1-based tanh cannot be
vectorized and was about a third of ``nn_outputs``.  perf of three 400-tick Scheme B runs at
batch 250 (samples relative to the unchanged ``puma_terms_lanes``): ``nn_outputs`` with libm's
tanh 0.43-0.45, with this one 0.35-0.36.  The update's commit of a weight row is one loop of
even length (the bias as an input 1.0) over distinct (restrict) W and dW, so W1's vectorizes.
A learning tick alone (outputs + update, 1,000 calls on a Scheme B job after a run, batch 250,
min of 7, load 0.8): 0.82 µs per row before both, 0.68 with the tanh, 0.61-0.62 with both.
Computing a layer's sums side by side (loops interchanged) measured no better and was left out.

Built for AVX (``-march=native`` here), the outputs of the paper's networks go four rows at a
time (``nn_outputs_lanes``, the plant's lockstep layout: arrays [..][NN_LANES], the lane loop
outermost around unrolled constant-size loops, each lane's weights read straight from its row),
the remainder one by one (``nn_outputs_row``).  Both are one source, ``nn_lanes.h``, which
``nn_batch.c`` includes for one lane and for four, as ``puma_lanes.h`` is for the plant; each
lane does the one-row code's operations in its order, so a row's bits do not depend on where
it sits, nor on the build (tests/jung_hsia/compiled/test_nn_lanes.py).  Written once, the
one-row code took the lanes' form (an input scale of ones where there is none, the switches
hoisted out of the loops).  Against the two hand-written copies it replaced, callgrind counts
fewer instructions in ``nn_outputs`` (a Scheme B job in a C harness): one row 6 % fewer (4 %
without learning), 250 rows 1.5 % (AVX2 lanes) and 10 % (SSE2, row by row), run-time sizes
(10 hidden units) 2.5 %; timed, old and new alternating (min of 15, four rounds), they are
alike within 1 % or the new is faster (a learning tick at batch 250: 0.283 -> 0.266 µs per row
with AVX, 0.380 -> 0.349 with SSE2).
With SSE2 alone they stay row by row: the lanes' weights come from four rows, two scalar loads
per two-double vector, which eat what the halved arithmetic saves.  Measured on the shared
2-core machine, old and new alternating in one run, µs per row and tick (min of 9), on a
Scheme B job at batch 250 after 200 ticks: outputs at -O2 0.249 one by one, 0.250 in lanes;
at -march=native 0.216 and 0.175 (the tick with the update, which stays row by row, 0.328 and
0.288).  perf of 250-row Scheme B chunks, nn_outputs' samples over puma_terms_lanes' (4 runs
each): -O2 0.35-0.36 one by one, 0.36-0.38 in lanes; -march=native 0.52-0.55 and 0.44-0.46.
Other sizes keep the row code: with run-time sizes the lanes' inner loops stay loops, which
gcc does not vectorize.
"""
from __future__ import annotations

from blocks.codegen.csource import c_define, c_unit

__all__ = ["NN_C", "NN_HEADERS", "MAX_INPUTS", "MAX_HIDDEN"]

#: the C: ``nn_batch.c``, next to this module, as one translation unit (the text of its
#: ``nn_lanes.h`` and ``puma_solve3.h`` (the torque compensator's 3×3 solve) where it includes
#: them, ``NN_HEADERS``), which compiles alone; the engine's library is built
#: from the real files (:func:`blocks.jung_hsia.compiled.batch.engine_sources`)
NN_HEADERS = ("nn_lanes.h", "puma_solve3.h")
NN_C = c_unit("nn_batch.c", NN_HEADERS, __package__)
#: the largest network the C takes (its NN_MAX_IN and NN_MAX_HIDDEN): it keeps a few per-row
#: vectors of these sizes on its stack
MAX_INPUTS, MAX_HIDDEN = c_define(NN_C, "NN_MAX_IN"), c_define(NN_C, "NN_MAX_HIDDEN")
