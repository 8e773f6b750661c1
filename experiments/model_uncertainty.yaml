# Model uncertainty: the controller's inertias are off by 20 %, the master's too
# large and the slave's too small (a, b, d scaled by 1.2 and 0.8; link lengths
# exact). The passivity checks must still pass (Theorem 1 item 1).
include: contact_static.yaml
paper: null                     # not one of the paper's figures: no comparison inherited
description: static contact, controller inertias +20 % (master) and -20 % (slave)
blocks:
  controller:
    parameters:
      master_model: [0.10668, 0.00864, 0.01356, 0.14, 0.14]   # 1.2 x (0.0889, 0.0072, 0.0113)
      slave_model: [2.992, 0.1676, 0.2288, 0.38, 0.36]        # 0.8 x (3.74, 0.2095, 0.286)
