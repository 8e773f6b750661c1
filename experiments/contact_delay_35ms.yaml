# Fig. 7: static hard contact, potential field and PVFC off (the controller's
# defaults), a 35 ms delay on both force sensors (master and slave, as in Section
# VI-B) switched on at 5.5 s, once the contact has settled: the contact force's
# peak-to-peak over the 0.5 s before the switch is under 5 % of the force it holds
# (tests/experiments/test_experiments_contact.py checks it). What the paper reports,
# and this run shows (experiments/README.md gives the measured figures): the contact
# goes unstable, the locked flywheel drains through the inertia scaling, the contact is stable
# again once it is empty, p(t) = 1 throughout (the shape flywheel keeps funding the
# feedforward), |qE| < 0.5 deg for both links, the force scaling that of the statics.
include: contact_static.yaml
description: static contact, 35 ms delay on both force sensors switched on at 5.5 s
time: {start: 0.0, stop: 12.0, step: 0.0005}
paper:
  figure: Fig. 7
  contact_end: 11.5
  after: 3.0
  claims:
    unstable_s: from the delay until the locked flywheel is empty
    locked_empty_s: 6.5           # "as the flywheel depletes energy (around 6.5 sec)"
    shape_empty_s: never          # "maintains sufficient energy level"
    p_off_s: never                # the feedforward cancellation stays on
    qE_max_deg: 0.5               # "error less than +-0.5 deg for both links"
    force_ratio: 6.4
    discharged_J: 5             # its energy inflow plot falls to about -5 J
    predicted_ratio: 5.6
blocks:
  human:
    # The hand holds the master until 11.5 s (the part file's own release at 4 s is
    # replaced: phases is a list, and a list in the including file wins).
    parameters:
      phases: [{from: 11.5, to: 1.0e9, mode: release}]
events:
  - {at: 5.5, block: sensing_delay, parameter: delay, value: 0.035}   # both sensors
