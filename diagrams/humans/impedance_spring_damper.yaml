# A human as a linear impedance Z(s) = (b s + k) / s per axis: spring k = 150 N/m
# and damper b = 8 N s/m about the hand's starting point, discretised by
# python-control (zero-order hold) at the block step.
type: LtiImpedance
parameters:
  system: {num: [8.0, 150.0], den: [1.0, 0.0]}
  channels: 2
