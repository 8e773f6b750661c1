# The teleoperation testbed without the Lee & Li controller: the paper's master arm,
# held by a human who reaches up, drives the paper's slave arm through a passive
# joint-space spring-damper (JointCoupling), and the slave's tip meets a stiff wall.
# Force sensors at both tips (first-order low-pass, then a delay line) are recorded.
#
# Swap the human or the wall in one line, e.g.
#   cosim run diagrams/teleop/pd_contact.yaml --set blocks.human.use=diagrams/humans/passive_hand.yaml
#   cosim run diagrams/teleop/pd_contact.yaml --set blocks.wall.use=diagrams/environments/wall_hunt_crossley.yaml
description: master + human, slave + wall, joint PD coupling, force sensors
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
  coupling:
    type: JointCoupling
    # Stiff enough to drag the slave (inertia ~3.7 kg m^2) within a second; damped.
    parameters: {stiffness: 40.0, damping: 4.0}
  f1_filter: {type: LowPass, parameters: {cutoff: 120.0, channels: 2}}
  f2_filter: {type: LowPass, parameters: {cutoff: 50.0, channels: 2}}
  f2_delay: {type: DelayLine, parameters: {channels: 2, delay: 0.0, max_delay: 0.5}}
bonds:
  - {between: [human.hand, master.tip], name: hand}
  - {between: [wall.contact, slave.tip], name: contact}
  - {between: [coupling.master, master.actuator], name: master_joints}
  - {between: [coupling.slave, slave.actuator], name: slave_joints}
connections:
  - {from: master.p, to: human.p}
  - {from: slave.p, to: wall.p}
  - {from: master.q, to: coupling.q_master}
  - {from: slave.q, to: coupling.q_slave}
  - {from: human.F, to: f1_filter.u, check_units: false}
  - {from: wall.F, to: f2_filter.u, check_units: false}
  - {from: f2_filter.y, to: f2_delay.u}
events:
  - {at: 3.0, block: f2_delay, parameter: delay, value: 0.035}   # sensing delay on in contact
