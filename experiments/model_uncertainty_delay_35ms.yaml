# Model uncertainty (+20 % / -20 %) together with the 35 ms sensing delay.
include: contact_delay_35ms.yaml
paper: null                     # not one of the paper's figures: no comparison inherited
description: 35 ms delay with controller inertias +20 % (master) and -20 % (slave)
blocks:
  controller:
    parameters:
      master_model: [0.10668, 0.00864, 0.01356, 0.14, 0.14]
      slave_model: [2.992, 0.1676, 0.2288, 0.38, 0.36]
