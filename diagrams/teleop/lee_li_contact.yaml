# The Lee & Li passive bilateral teleoperator: the paper's master and slave arms
# (FMUs), a human reaching up with the master, a stiff wall above the slave, force
# sensors low-passed at 120 Hz (human side) and 50 Hz (slave side) behind one delay
# line (zero unless an experiment switches it on), and the passive
# controller at 500 Hz while the plants step at 2 kHz.
description: Lee & Li teleoperator, static contact with a stiff wall
time: {start: 0.0, stop: 6.0, step: 0.0005}
blocks:
  master:
    use: ../robots/lee_li_master.yaml
    parameters: {q0_1: 0.3, q0_2: 1.2}
  slave:
    use: ../robots/lee_li_slave.yaml
    parameters: {q0_1: 0.3, q0_2: 1.2}
  human:
    use: ../humans/intent_reach.yaml
  wall:
    use: ../environments/wall_kelvin_voigt.yaml
  controller:
    type: LeeLiController
    step: 0.002                     # 500 Hz, as in the paper (also the block's default)
    parameters:
      rho: 15.0                     # power scaling
      eta: 0.6                      # inertia scaling
      Kp: [60.0, 30.0]              # coordination spring [N m/rad]
      Kv: [6.0, 3.0]                # coordination damper [N m s/rad]
      E_locked0: 2.0                # initial flywheel energies [J]
      E_shape0: 2.0
  f1_filter: {type: LowPass, parameters: {cutoff: 120.0, channels: 2}}
  f2_filter: {type: LowPass, parameters: {cutoff: 50.0, channels: 2}}
  # One delay line for both force sensors (channels 0-1 master, 2-3 slave): Section VI-B
  # delays master and slave force sensing alike, so one event (or one swept value)
  # sets both. Zero here; the delayed-contact experiments switch it on.
  sensing_delay: {type: DelayLine, parameters: {channels: 4, delay: 0.0, max_delay: 0.5}}
bonds:
  - {between: [human.hand, master.tip], name: hand}
  - {between: [wall.contact, slave.tip], name: contact}
  - {between: [controller.master, master.actuator], name: master_control}
  - {between: [controller.slave, slave.actuator], name: slave_control}
connections:
  - {from: master.p, to: human.p}
  - {from: slave.p, to: wall.p}
  - {from: master.q, to: controller.q_master}
  - {from: slave.q, to: controller.q_slave}
  - {from: human.F, to: f1_filter.u, check_units: false}
  - {from: f1_filter.y, to: "sensing_delay.u[0:2]"}
  - {from: "sensing_delay.y[0:2]", to: controller.f_master, check_units: false}
  - {from: wall.F, to: f2_filter.u, check_units: false}
  - {from: f2_filter.y, to: "sensing_delay.u[2:4]"}
  - {from: "sensing_delay.y[2:4]", to: controller.f_slave, check_units: false}
audit:
  groups:
    teleoperator:          # energetic passivity (3): scaled human + environment supply
      blocks: [master, slave, controller]
      weights: {master.tip: controller.rho}
      storage:             # kappa_rho(0) (5) plus the controller storage kappa_c(0) (63)
        - {signal: master.E_kinetic, weight: controller.rho}
        - slave.E_kinetic
        - controller.kappa_c
    controller:            # controller passivity (4)/(64)
      blocks: [controller]
      weights: {controller.master: controller.rho}
      storage: [controller.kappa_c]
