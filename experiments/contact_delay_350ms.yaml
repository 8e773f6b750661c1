# Fig. 9: the same static contact with a 350 ms force-sensing delay switched on at
# 3.5 s; the run is longer because the slow oscillation takes longer to use up the
# flywheels: the locked flywheel empties at about 10 s, then region C (76) switches the
# shape feedforward off (p = 0) at about 16 s and the contact settles by 19 s.
include: contact_static.yaml
description: static contact, 350 ms force-sensing delay switched on at 3.5 s
time: {start: 0.0, stop: 24.0, step: 0.0005}
blocks:
  human:
    parameters:
      phases: [{from: 23.5, to: 1.0e9, mode: release}]
events:
  - {at: 3.5, block: f2_delay, parameter: delay, value: 0.35}
