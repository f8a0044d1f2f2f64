"""The paper's sections of ``blocks analyze``: the computed-torque loop's error dynamics, the
sampled and the arm loop, the NN's learning loop and its η edge. :mod:`.sections` registers
them with the toolkit's analysis (:mod:`blocks.analysis.sections`) when the study loads."""
