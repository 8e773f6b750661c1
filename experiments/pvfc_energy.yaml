# Energetic passivity of PVFC (Lee & Li, Section VI-A, Fig. 6): the operator releases
# the coordinated teleoperator twice from the same pose, once with a 30 N push and once
# with a 7 N push on the master tip. PVFC (41)-(47) keeps the locked kinetic energy the
# push gave, so the desired path is followed at two speeds, in the ratio
# sqrt(E_kin,30N / E_kin,7N). At the end of the path the hand catches the device,
# PVFC is switched off and the hand carries it back to the start (the return path).
#
# This file is the 30 N case. The 7 N case is the same experiment with the push scaled
# by 7/30 and, because that path takes 4.35 s longer (6.19 s instead of 1.84 s to
# reach the catch pose), the catch time moved:
#
#   cosim run experiments/pvfc_energy.yaml \
#     --set 'blocks.human.parameters.phases=[{from: 0.5, to: 0.55, mode: release, push: [5.4759, 4.3605]}, {from: 0.55, to: 6.19, mode: release}]' \
#     --set 'blocks.human.parameters.waypoints=[{t: 0.5, p: [-0.00289, -0.19797]}, {t: 6.19, p: [0.19723, -0.01725]}, {t: 6.69, p: [0.19723, -0.01725]}, {t: 8.69, p: [0.14, -0.14]}, {t: 10.69, p: [-0.00289, -0.19797]}]' \
#     --set events.0.at=6.19 --set time.stop=11.19
#
# (tests/test_experiments_guidance.py runs both.)
include: ../diagrams/teleop/lee_li_contact.yaml
description: PVFC passivity, two releases (30 N here; 7 N by override) then a return with PVFC off
# 0.5 s hold, 0.05 s push, 1.29 s along the path, 0.5 s catch, 4 s return, 0.5 s rest.
time: {start: 0.0, stop: 6.84, step: 0.0005}
blocks:
  # Both robots start coordinated and ON the desired path: distal joint at -90 deg
  # relative to the proximal one (field_q2), proximal joint at -0.8 rad. The slave tip is then
  # straight below its base, (0.0065, -0.523) m, at the path radius sqrt(0.38^2 + 0.36^2).
  # On this path M_L(q) = rho M1 + M2 does not depend on q (c2 = 0), so the locked
  # kinetic energy fixes the path speed: qd_1 = sqrt(2 E_kin / M_L[0,0]).
  master:
    parameters: {q0_1: -0.8, q0_2: -1.5707963267948966}
  slave:
    parameters: {q0_1: -0.8, q0_2: -1.5707963267948966}
  # No wall (FreeSpace): Fig. 6 has no contact. The slave tip stays below y = 0 here, far
  # from the testbed's wall at y = 0.485 m, but free space makes that explicit.
  wall:
    use: ../diagrams/environments/free_space.yaml
  human:
    parameters:
      # Grip damping 40 N s/m instead of the part's 10: the locked system appears as
      # about 5 kg at the master tip (eta M_L / (rho |J|^2)), and with 10 N s/m the hand's
      # 300 N/m spring would let it swing past every waypoint (damping ratio 0.13; 0.5 here).
      damping: 40.0
      # Master tip positions [m] (forward kinematics of the 0.14 m + 0.14 m master):
      # start q = (-0.8, -pi/2); catch q = (40 deg, -pi/2), where the 30 N run arrives
      # at 1.84 s; the return passes through q = (0, -pi/2) so that it stays near the
      # path instead of cutting across towards the master's base.
      waypoints:
        - {t: 0.5, p: [-0.00289, -0.19797]}     # hold the start pose
        - {t: 1.84, p: [0.19723, -0.01725]}     # catch pose, reached when the hand grips again
        - {t: 2.34, p: [0.19723, -0.01725]}     # stop the device there
        - {t: 4.34, p: [0.14, -0.14]}           # return path, PVFC off
        - {t: 6.34, p: [-0.00289, -0.19797]}    # back at the start
      phases:
        # The push: the hand lets go of its spring and flicks the tip with 30 N for
        # 50 ms. Direction (0.7823, 0.6229) = J1^-T M_L e1 normalised at the start
        # pose: the locked system then accelerates along the path (proximal joint
        # only), so both pushes inject energy into path motion and not into a detour.
        - {from: 0.5, to: 0.55, mode: release, push: [23.468, 18.688]}
        # No human force until the catch: only PVFC acts on the locked system.
        - {from: 0.55, to: 1.84, mode: release}
        # From 1.84 s no phase applies: the hand holds (grips) again.
  controller:
    parameters:
      pvfc_on: 1          # guidance on from the start (it does nothing while v_L = 0)
      # sigma 5: holds v_L on the field direction (cosine 0.998 50 ms after the push
      # ends, 1 - 1e-12 at the catch); with sigma 1 a digression takes seconds to die
      # out (see tool_rendering.yaml).
      sigma: 5.0
      field_q2: -1.5707963267948966   # the paper's path: distal joint at -90 deg relative
      # E_V, field_rate, field_gain, field_blend: the block's defaults (0.5 J, 1 rad/s,
      # 2 1/s, 0.5). E_V only normalises the field; the speed comes from the push.
      potential_on: 0     # the paper turns the potential field off for Fig. 6
events:
  # The hand has the device again: PVFC off for the return path (Fig. 6).
  - {at: 1.84, block: controller, parameter: pvfc_on, value: 0}
