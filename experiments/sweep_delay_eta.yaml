# A sweep over the force-sensing delay and the inertia scaling of the Lee & Li
# teleoperator in static contact (contact_delay_35ms.yaml: the delay is switched on
# on both force sensors at 5.5 s by its one event, events[0] after the includes). Run it with
#   cosim sweep experiments/sweep_delay_eta.yaml
# Each point is one 12 s run (two at a time on the 2 worker processes of the
# embedded cluster): the 12 points take about 36 s on 2 cores.
# sweep.html shows, over delay x eta, both passivity margins, the bond residuals,
# the largest coordination error and when each flywheel runs dry.
include: contact_delay_35ms.yaml
paper: null                     # not one of the paper's figures: no comparison inherited
description: static contact, force-sensing delay x inertia scaling eta
sweep:
  description: delay 0 / 35 / 100 / 350 ms (both sensors, switched on at 5.5 s) x eta 0.6 / 1.0 / 1.5
  grid:
    events.0.value: [0.0, 0.035, 0.1, 0.35]
    blocks.controller.parameters.eta: [0.6, 1.0, 1.5]
  seed: 1
