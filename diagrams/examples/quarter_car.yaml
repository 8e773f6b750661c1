# A quarter car over a road bump, split for co-simulation at the suspension.
#
# The chassis (sprung mass, 250 kg) is a plain Mass: suspension force in, velocity out.
# The wheel block holds everything under it: the suspension spring k_s and damper c_s,
# the unsprung mass m_u and the tyre k_t over a raised-cosine bump of the road
# (5 cm high, from t = 0.1 s, 0.1 s long). Its suspension port is an impedance: it
# takes the chassis velocity, held over each step, integrates the deflection itself
# (RK4, 10 substeps) and returns the suspension force on the chassis.
#
# Positions are deviations from static equilibrium (no gravity). Power is positive into
# each block; the wheel's E_port is the energy in through its port as it integrates it,
# and its balance is E_port + W_road = change of E_stored + E_dissipated (the road is a
# source). The coupling, sampled every 1 ms, adds energy of its own: the audit compares
# the sampled port energy with the wheel's E_port, and cosim.blocks.quarter_car
# .monolithic_reference gives the uncoupled trajectory. The wheel declares W_road as its
# supplied energy, so the audit's balance of the block adds it to what entered the port.
description: quarter car (chassis Mass + QuarterCarWheel) over a road bump
time: {start: 0.0, stop: 2.0, step: 0.001}
blocks:
  chassis:
    type: Mass
    parameters: {m: 250.0}          # sprung mass [kg]
  wheel:
    type: QuarterCarWheel
    parameters:
      m_u: 40.0                     # unsprung mass [kg]
      k_s: 16000.0                  # suspension stiffness [N/m]
      c_s: 1000.0                   # suspension damping [N s/m]
      k_t: 160000.0                 # tyre stiffness [N/m]
      c_t: 0.0                      # tyre damping [N s/m]
      bump_height: 0.05             # [m]
      bump_start: 0.1               # [s]
      bump_duration: 0.1            # [s]
      substeps: 10                  # RK4 steps per 1 ms communication step
bonds:
  - {between: [wheel.suspension, chassis.flange], name: suspension}
record: all
