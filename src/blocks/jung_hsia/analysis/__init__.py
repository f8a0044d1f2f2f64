"""The paper's sections of ``blocks analyze``: the computed-torque loop's error dynamics, the
NN's learning loop and its η edge."""
