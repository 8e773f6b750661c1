# Tool dynamics rendering (Lee & Li, Section VI-A, Figs. 4-5), condensed to 15.5 s:
#   0.5 - 7.3 s   region A: the operator slides the teleoperator along the edge of an
#                 elliptic potential field in the slave's plane (the field as a rail);
#   7.3 - 10.5 s  the hand lets go and PVFC, switched on at the same instant, brings
#                 the coordinated teleoperator onto the desired path with no human force;
#   10.5 - 15.5 s the hand grips again (PVFC off), carries the slave up to the wall and
#                 holds a static hard contact.
# Everything else is the testbed diagrams/teleop/lee_li_contact.yaml: the paper's
# robots, rho = 15, eta = 0.6, the controller at 500 Hz on 2 kHz plants, the 120 Hz /
# 50 Hz force sensors and the 33 kN/m wall y = 0.485 m (normal down) above the slave.
# How the waypoints were computed: slave tip targets in the slave's plane -> slave
# inverse kinematics (elbow branch q2 < 0) -> master forward kinematics, since the
# coordination makes q_master = q_slave. All positions are in metres, angles in rad.
include: ../diagrams/teleop/lee_li_contact.yaml
description: tool rendering - potential-field rail, PVFC guidance, static wall contact
time: {start: 0.0, stop: 15.5, step: 0.0005}
blocks:
  # Both robots start coordinated with the slave tip at (0, -0.55), 1 cm inside the
  # bottom of the allowed ellipse: q = inverse kinematics of the slave, elbow down
  # (q2 < 0, the branch of the paper's path, distal joint at -90 deg).
  master:
    parameters: {q0_1: -0.86191549, q0_2: -1.46644035}
  slave:
    parameters: {q0_1: -0.86191549, q0_2: -1.46644035}
  # The wall of the testbed stays: the desired path (radius 0.5235 m about the slave's
  # base) meets it at (0.197, 0.485), inside the allowed ellipse, so the contact needs
  # no potential-field force (T_PE = 0, as in the paper) and the guidance phase
  # (proximal angle up to about 80 deg, slave tip y < 0.32 m) never reaches it.
  human:
    parameters:
      # Grip damping 40 N s/m instead of the part's 10: the locked system appears as
      # about 5 kg at the master tip (eta M_L / (rho |J|^2)), and with 10 N s/m the hand's
      # 300 N/m spring would swing it past every waypoint (damping ratio 0.13; 0.5 here).
      # The hand's stiffness stays 300 N/m.
      damping: 40.0
      waypoints:
        - {t: 0.5, p: [-0.00506321, -0.20798485]}  # start pose held
        # Region A, the rail: slave targets 5 cm outside the ellipse along its outward
        # normal at polar angles -90, -70, -50, -30, -10 deg, 1.5 s apart (min-jerk
        # moves). The barrier (2.5 kN/m) against the hand's 300 N/m spring keeps the
        # slave tip 7.7 to 12.4 mm outside the edge all along (measured): the operator
        # feels the edge, about 4 N at the hand, and slides along it.
        - {t: 1.0, p: [-0.00428, -0.23073]}     # slave target (0.000, -0.610), q (-56.6, -69.0) deg
        - {t: 2.5, p: [0.07468, -0.22077]}      # slave target (0.208, -0.580), q (-37.7, -67.3) deg
        - {t: 4.0, p: [0.14931, -0.18694]}      # slave target (0.403, -0.488), q (-20.1, -62.6) deg
        - {t: 5.5, p: [0.21126, -0.12809]}      # slave target (0.563, -0.331), q (-3.2, -56.1) deg
        - {t: 7.0, p: [0.24812, -0.04780]}      # slave target (0.657, -0.118), q (14.6, -51.0) deg
        # Released from 7.3 s to 10.5 s (the intent is not felt meanwhile). At 10.5 s
        # the hand grips where the device then is, q = (79.6, -89.9) deg, which is what
        # this experiment computes for that time (measured, then written here).
        - {t: 10.5, p: [0.16176, 0.11371]}
        # The approach: 5 mm (slave: 13 mm) short of the wall at the point where the
        # path meets it, q = (111.35, -90) deg, then 3 cm further up in master
        # coordinates (about 8 cm beyond the wall for the slave), so the hand pushes
        # with about 300 N/m x 3 cm = 9 N in the static contact.
        - {t: 12.5, p: [0.07950, 0.17637]}
        - {t: 13.5, p: [0.07887, 0.21136]}
      phases:
        # Let go while the tip presses on the barrier: the barrier throws the
        # teleoperator inwards, mostly folding the distal joint, a direction well off
        # the field's (cosine 0.74 with it 0.2 s later). No push is needed to make it
        # digress, and no human force acts until the hand grips again.
        - {from: 7.3, to: 10.5, mode: release}
        # From 10.5 s no phase applies: the hand holds.
  controller:
    parameters:
      # sigma 5: the field direction is reached in about 1 s after the release (with
      # sigma 1 the distal joint swings past -120 deg and is still 27 deg off -90 deg
      # at the catch, 3.2 s later). The other field parameters are the block's defaults
      # (E_V 0.5 J, field_rate 1 rad/s counter-clockwise, field_gain 2 1/s, blend 0.5).
      sigma: 5.0
      # The paper's path: proximal joint turning, distal joint at -90 deg relative.
      field_q2: -1.5707963267948966
      # The allowed region of the slave's plane: an ellipse about the slave's base with
      # radii 0.62 m (x) and 0.56 m (y), the paper's kidney-shaped region made an
      # ellipse. Its narrowest radius (0.56 m) keeps the desired path (0.5235 m) inside,
      # and the wall contact point (0.197, 0.485) is inside it too.
      slave_region: [0.0, 0.0, 0.62, 0.56]
      slave_region_stiffness: 2500.0     # the paper's 2.5 kN/m
      # pvfc_on stays 0 (the block's default) until the event below; the master has
      # no region of its own (master_region_stiffness 0, the default).
events:
  - {at: 7.3, block: controller, parameter: pvfc_on, value: 1}    # released: guidance on
  - {at: 10.5, block: controller, parameter: pvfc_on, value: 0}   # gripped again: guidance off
