# Energetic passivity of PVFC (Lee & Li, Section VI-A, Fig. 6): in one run the operator
# releases the coordinated teleoperator twice from the same pose, first with a 30 N push
# and then with a 7 N push on the master tip. PVFC (41)-(47) keeps the locked kinetic
# energy each push gave, so the desired path is followed at two speeds, in the ratio
# sqrt(E_kin,30N / E_kin,7N). At the end of each path the hand catches the device,
# PVFC is switched off and the hand carries it back to the start (the return path);
# PVFC is switched on again before the second push.
#
# Times: compact ones of our own, not the paper's 17 s and 30 s (its long holds before
# each push add nothing here but run time). Each catch is at the measured arrival at
# the catch pose (proximal joint at 40 deg), rounded up to the 2 ms controller grid:
# the 30 N path takes 1.288 s from the end of its push, the 7 N path 5.626 s (the
# paper: about 1 s and 3 s).
#
#    0    - 0.5    hold the start pose (PVFC on; it does nothing while v_L = 0)
#    0.5  - 0.55   push 30 N
#    0.55 - 1.84   released: PVFC alone moves the locked system along the path
#    1.84          first catch (arrival at 1.838 s), PVFC off
#    1.84 - 6.34   stop at the catch pose (0.5 s), return via q = (0, -pi/2) (4 s)
#    6.34 - 9.0    rest at the start pose; PVFC on again at 8.5 s
#    9.0  - 9.05   push 7 N
#    9.05 - 14.68  released along the path
#   14.68          second catch (arrival at 14.676 s), PVFC off
#   14.68 - 19.18  stop at the catch pose, return as before
#   19.18 - 19.68  rest
#
# The 2.66 s of rest after the first return let the hand's spring settle the device (it
# swings past the start pose and rings down): at 9.0 s its joints are 0.003 deg from
# where the first push started, turning at 7e-4 rad/s (0.3 % of the 7 N path speed), so
# the second push starts from the first one's state.
include: ../diagrams/teleop/lee_li_contact.yaml
description: PVFC passivity, a 30 N then a 7 N release from one pose, each return with PVFC off
time: {start: 0.0, stop: 19.68, step: 0.0005}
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
      # start q = (-0.8, -pi/2); catch q = (40 deg, -pi/2); the return passes through
      # q = (0, -pi/2) so that it stays near the path instead of cutting across towards
      # the master's base. While the hand has let go its intent does not act (grip 0);
      # at each catch the intent is at the catch pose, at rest.
      waypoints:
        - {t: 0.5, p: [-0.00289, -0.19797]}     # hold the start pose
        - {t: 1.84, p: [0.19723, -0.01725]}     # catch pose, reached when the hand grips again
        - {t: 2.34, p: [0.19723, -0.01725]}     # stop the device there
        - {t: 4.34, p: [0.14, -0.14]}           # return path, PVFC off
        - {t: 6.34, p: [-0.00289, -0.19797]}    # back at the start
        - {t: 9.0, p: [-0.00289, -0.19797]}     # rest there until the second push
        - {t: 14.68, p: [0.19723, -0.01725]}    # catch pose of the 7 N release
        - {t: 15.18, p: [0.19723, -0.01725]}    # stop the device there
        - {t: 17.18, p: [0.14, -0.14]}          # return path, PVFC off
        - {t: 19.18, p: [-0.00289, -0.19797]}   # back at the start
      phases:
        # The pushes: the hand lets go of its spring and flicks the tip for 50 ms.
        # Direction (0.7823, 0.6229) = J1^-T M_L e1 normalised at the start pose: the
        # locked system then accelerates along the path (proximal joint only), so both
        # pushes inject energy into path motion and not into a detour. 30 N first, then
        # the same push scaled by 7/30.
        - {from: 0.5, to: 0.55, mode: release, push: [23.468, 18.688]}
        # No human force until the catch: only PVFC acts on the locked system.
        - {from: 0.55, to: 1.84, mode: release}
        - {from: 9.0, to: 9.05, mode: release, push: [5.4759, 4.3605]}
        - {from: 9.05, to: 14.68, mode: release}
        # Outside these phases the hand holds (grips).
  controller:
    parameters:
      pvfc_on: 1          # guidance on from the start (it does nothing while v_L = 0)
      # sigma 5: holds v_L on the field direction (cosine 0.999 50 ms after the push
      # ends, 1 - 8e-12 at the catch); with sigma 1 a digression takes seconds to die
      # out (see tool_rendering.yaml).
      sigma: 5.0
      field_q2: -1.5707963267948966   # the paper's path: distal joint at -90 deg relative
      # E_V, field_rate, field_gain, field_blend: the block's defaults (0.5 J, 1 rad/s,
      # 2 1/s, 0.5). E_V only normalises the field; the speed comes from the push.
      potential_on: 0     # the paper turns the potential field off for Fig. 6
events:
  # The hand has the device again: PVFC off for the return paths (Fig. 6), on again
  # while the hand holds the start pose before the second push.
  - {at: 1.84, block: controller, parameter: pvfc_on, value: 0}
  - {at: 8.5, block: controller, parameter: pvfc_on, value: 1}
  - {at: 14.68, block: controller, parameter: pvfc_on, value: 0}
