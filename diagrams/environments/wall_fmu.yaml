# The wall of wall_kelvin_voigt.yaml as an FMU (fmus/wall, FMI 2.0 CS + ME): the same
# equations, parameters and signal names (p, v in; F, E_stored, E_dissipated,
# penetration out; port `contact`), so a diagram can swap
#   use: ../environments/wall_kelvin_voigt.yaml   ->   use: ../environments/wall_fmu.yaml
# and get the same trajectories (to the bit in co-simulation). Hunt-Crossley: set
# law: 1 and the parameters of wall_hunt_crossley.yaml (stiffness, exponent, damping).
fmu: ../../fmus/wall
parameters:
  law: 0                       # 0 Kelvin-Voigt, 1 Hunt-Crossley
  point_x: 0.0                 # [m] a point on the wall surface
  point_y: 0.485
  normal_x: 0.0                # into free space (normalised by the FMU)
  normal_y: -1.0
  stiffness: 3.3e4             # [N/m]
  damping: 300.0               # [N.s/m]
  exponent: 1.5                # Hunt-Crossley only
energy: {stored: E_stored, dissipated: E_dissipated}
vectors:                       # the FMU's scalars as the native Wall's vector signals
  p: [p_x, p_y]                # tip position [m]
  v: [v_x, v_y]                # tip velocity [m/s]
  F: [F_x, F_y]                # contact force on the robot [N]
ports:
  contact: {kind: LinearMechanicalPort, effort: F, flow: v}
