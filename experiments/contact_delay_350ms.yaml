# Fig. 9: the same static contact with a 350 ms delay on both force sensors switched
# on at 5.5 s. The paper shows two phases: the inertia scaling drives a first
# instability until the locked flywheel is empty (4-13 s there), then the delayed
# feedforward cancellation a second one until the shape flywheel falls below its
# threshold (about 30 s), after which p(t) = 0 and the contact is stable with >= 2 deg
# of coordination error. Here the first phase is reproduced (the locked flywheel
# empties at about 14 s) but not the second: with these gains the delayed
# feedforward does not destabilise the contact and the shape flywheel gains energy
# (it recaptures damping). experiments/fig9_sweep.py sweeps the coordination
# bandwidth and the shape flywheel to show what it would take (experiments/README.md).
include: contact_static.yaml
description: static contact, 350 ms delay on both force sensors switched on at 5.5 s
time: {start: 0.0, stop: 24.0, step: 0.0005}
paper:
  figure: Fig. 9
  contact_end: 23.5
  after: 3.0
  claims:
    unstable_s: 4-13 s (inertia scaling), then 13-30 s (feedforward cancellation)
    locked_empty_s: 13
    shape_empty_s: 30             # "falls below the threshold (around 30 sec)"
    p_off_s: from about 30 s
    # (no qE_max_deg: the paper states no bound of the error during the instability;
    # its Fig. 9 plot of the coordination error spans -1 to 2.5 deg)
    qE_final_deg: 2               # "drastically degraded coordination (>= 2 deg)"
    force_ratio: 6.1
    predicted_ratio: 5.6
blocks:
  human:
    parameters:
      phases: [{from: 23.5, to: 1.0e9, mode: release}]
events:
  - {at: 5.5, block: sensing_delay, parameter: delay, value: 0.35}   # both sensors
