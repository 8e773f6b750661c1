# One mass-spring-damper FMU on its own: the reference case against fmpy.simulate_fmu.
description: mass-spring-damper FMU (FMI 2.0 co-simulation), free oscillation from x0
time: {start: 0.0, stop: 10.0, step: 0.001}
blocks:
  plant:
    fmu: ../../fmus/msd          # a source FMU: compiled and cached on first use
    parameters: {m: 1.0, k: 100.0, c: 0.5, x0: 0.1}
    energy: {stored: E_stored, dissipated: E_dissipated}
    ports:
      flange: {kind: LinearMechanicalPort, effort: F, flow: v, energy: E_port}
record: [plant.x, plant.v, plant.E_stored, plant.E_dissipated, plant.E_port]
