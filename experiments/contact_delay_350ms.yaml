# Fig. 9: the static contact with a 350 ms delay on both force sensors, switched on at
# 5.5 s, with the testbed's soft coordination. The paper shows two phases: the inertia
# scaling drives a first instability until the locked flywheel is empty, then the
# delayed feedforward cancellation a second one until the shape flywheel falls below
# its threshold, after which p(t) = 0 and the contact is stable with >= 2 deg of
# coordination error. Both phases appear here (experiments/README.md gives the times).
#
# What differs from contact_static.yaml, and why:
# - The testbed's coordination gains (diagrams/teleop/lee_li_contact.yaml), Kp 60 / 30
#   N m/rad, Kv 6 / 3 N m s/rad, not the derived 5 / 10 Hz ones: with those the shape
#   flywheel recaptures coordination damping faster than the delayed feedforward draws
#   (experiments/fig9_sweep.py), and the second phase never comes.
# - Region C constants derived for these gains at the contact pose
#   (tuning.region_c_constants; tests/experiments/test_experiments_contact.py checks).
# - D_max 0.5 N m sizes region C (76) so that its threshold, 2 D_max / (gamma delta_v)
#   sqrt(V) = 1.335 sqrt(V) J, is what the paper calls the shape flywheel's threshold.
#   It is far below the 19 N m of |F_E| held in static contact: assumption (40) fails,
#   so region C is the switching rule here, not Theorem 2's guarantee of p = 1.
# - 40 s, the hand letting go at 39.5 s: the second phase ends after 25 s.
include: contact_static.yaml
description: static contact, 350 ms delay on both force sensors switched on at 5.5 s, testbed gains
time: {start: 0.0, stop: 40.0, step: 0.0005}
paper:
  figure: Fig. 9
  contact_end: 39.5
  after: 3.0
  # The paper gives no onset; its first instability starts at 4 s, ours soon after the
  # delay comes on at 5.5 s (the first timed event on sensing_delay).
  onset: {paper_s: 4.0, block: sensing_delay}
  claims:
    unstable_s: 4-13 s (inertia scaling), then 13-30 s (feedforward cancellation)
    locked_empty_s: 13
    # "When the shape system flywheel also depletes energy below the threshold (around
    # 30sec), the feedforward cancellation is turned off (p(t) = 0 from (67))": region
    # C's threshold, not empty; p switches several times around then (the paper's (79))
    shape_empty_s: below the threshold, not empty
    p_off_s: several switchings around 30 s, then off
    p_final_off_s: 30
    # the paper states no bound of the error during the instability (its Fig. 9 plot
    # of the coordination error spans -1 to 2.5 deg): null drops the static one
    qE_max_deg: null
    qE_final_deg: ">= 2"          # "drastically degraded coordination (>= 2 deg)"
    force_ratio: 6.1
    discharged_J: 13            # its energy inflow plot falls to about -13 J
    predicted_ratio: 5.6
blocks:
  controller:
    parameters:
      Kp: [60.0, 30.0]            # [N m/rad]
      Kv: [6.0, 3.0]              # [N m s/rad]
      gamma: 3.6223               # [1/s]
      delta_v: 0.20680            # [sqrt(kg) m]
      epsilon: 2.7847             # [1/s]
      D_max: 0.5                  # [N m]
  human:
    parameters:
      phases: [{from: 39.5, to: 1.0e9, mode: release}]
events:
  - {at: 5.5, block: sensing_delay, parameter: delay, value: 0.35}   # both sensors
