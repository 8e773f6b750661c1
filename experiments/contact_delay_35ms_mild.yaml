# Fig. 8, above: the 35 ms delayed contact of contact_delay_35ms.yaml with the operator
# pushing less: the hand reaches 15 mm up instead of 35 mm, so the slave holds the wall
# with about a third of the force (experiments/README.md gives it). The instability is milder: the locked flywheel drains
# more slowly and the contact stays unstable longer before it is stable again, so the
# run is longer: the hand holds until 17.5 s.
include: contact_delay_35ms.yaml
description: 35 ms delay on both sensors, mild forcing (16 N at the wall)
time: {start: 0.0, stop: 18.0, step: 0.0005}
paper:
  figure: Fig. 8, above (mild instability)
  contact_end: 17.5
  after: 3.0
  claims:
    unstable_s: about 10 s of instability
    locked_empty_s: slower depletion than the aggressive case
    shape_empty_s: never
    p_off_s: never
    qE_max_deg: 0.5
    force_ratio: 6.4
    discharged_J: null            # Fig. 8 plots no energy inflow
    predicted_ratio: 5.6
blocks:
  human:
    parameters:
      phases: [{from: 17.5, to: 1.0e9, mode: release}]
      waypoints:                      # master tip positions [m]; a list replaces the part's
        - {t: 0.5, p: [0.1436, 0.1811]}
        - {t: 2.0, p: [0.1436, 0.1961]}
