# Figs. 7-8: static hard contact, potential field and PVFC off (the controller's
# defaults), a 35 ms delay in the slave's force sensing switched on at 3.5 s, once
# the contact has settled. Expected: the contact oscillates, the locked flywheel
# drains through the inertia scaling, and the oscillation dies out once it is empty;
# the scaled environment supply never goes below -(initial storage).
include: contact_static.yaml
description: static contact, 35 ms force-sensing delay switched on at 3.5 s
time: {start: 0.0, stop: 10.0, step: 0.0005}
blocks:
  human:
    # The hand holds the master until 9.5 s (the part file's own release at 4 s is
    # replaced: phases is a list, and a list in the including file wins).
    parameters:
      phases: [{from: 9.5, to: 1.0e9, mode: release}]
events:
  - {at: 3.5, block: f2_delay, parameter: delay, value: 0.035}
