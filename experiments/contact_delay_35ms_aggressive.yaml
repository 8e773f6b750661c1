# Fig. 8, below: the 35 ms delayed contact of contact_delay_35ms.yaml with the operator
# pushing harder: the hand reaches 60 mm up instead of 35 mm, so the slave holds the
# wall with about twice the force (experiments/README.md gives it). The instability is more aggressive: the locked
# flywheel drains faster and the contact is stable again sooner.
include: contact_delay_35ms.yaml
description: 35 ms delay on both sensors, aggressive forcing (90 N at the wall)
paper:
  figure: Fig. 8, below (aggressive instability)
  contact_end: 11.5
  after: 3.0
  claims:
    unstable_s: about 1 s of instability
    locked_empty_s: faster depletion than the mild case
    shape_empty_s: never
    p_off_s: never
    qE_max_deg: 0.5
    force_ratio: 6.4
    discharged_J: null            # Fig. 8 plots no energy inflow
    predicted_ratio: 5.6
blocks:
  human:
    parameters:
      waypoints:                      # master tip positions [m]; a list replaces the part's
        - {t: 0.5, p: [0.1436, 0.1811]}
        - {t: 2.0, p: [0.1436, 0.2411]}
