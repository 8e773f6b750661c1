# The 35 ms case with the flywheel limits removed (passive_on: 0): every feedforward
# action is applied in full whatever the flywheels hold. Expected: the audit fails,
# and the energy the controller generates exceeds its initial storage many times.
include: contact_delay_35ms.yaml
paper: null                     # not one of the paper's figures: no comparison inherited
description: 35 ms delay, passive implementation off
blocks:
  controller:
    parameters: {passive_on: 0}
