"""Pure-numpy maths of the Jung-Hsia neural-network prefilter (paper Sections III-V).

``network`` holds the batched two-layer feedforward net (forward pass, backprop, the
momentum update of eq. 18); ``gradients`` holds the plant Jacobian of eq. 17 and the two
forms of the output error fed to backprop (eq. 16 as printed, and the error-equation
residual). Everything is batch-first: row ``b`` of every array is an independent network.
"""
