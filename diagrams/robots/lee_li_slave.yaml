# The slave robot of Lee & Li, Section VI, as a reusable part:
# `use: robots/lee_li_slave.yaml`. A 2-link planar arm (no gravity) on the
# planar2link FMU; inertia parameters and link lengths from PAPER_NOTES item 2
# (/work/shared/PAPER_NOTES.md): M = [[a + 2 b c2, d + b c2], [d + b c2, d]].
# Friction is off (viscous_i, coulomb_i = 0) unless a diagram sets it.
# One RK4 step per 0.5 ms communication step (n_substeps: 1): the arm's own
# dynamics are smooth at that step, and the coupling error is set by the torques
# and contact forces held over the step, not by the arm's integrator. Against 10
# substeps the 10 s contact experiment moves q by 4e-12 rad and the torques by
# 9e-10 relative.
fmu: ../../fmus/planar2link
parameters: {n_substeps: 1, a: 3.74, b: 0.2095, d: 0.286, l1: 0.38, l2: 0.36}   # kg m^2, m; PAPER_NOTES item 2
energy: {stored: E_kinetic, dissipated: E_dissipated}
vectors:                       # the FMU's scalars as the vectors the other blocks use
  tau: [tau_1, tau_2]          # joint torques in [N.m]
  F: [F_x, F_y]                # Cartesian force on the tip in [N]
  q: [q_1, q_2]                # joint angles [rad]
  qd: [qd_1, qd_2]             # joint velocities [rad/s]
  p: [p_x, p_y]                # tip position [m]
  v: [v_x, v_y]                # tip velocity [m/s]
ports:
  actuator: {kind: AngularMechanicalPort, effort: tau, flow: qd, energy: E_actuator}
  tip: {kind: LinearMechanicalPort, effort: F, flow: v, energy: E_tip}
