# The mass-spring-damper FMU as a reusable part: `use: parts/msd_plant.yaml`.
fmu: ../../fmus/msd
parameters: {m: 1.0, k: 100.0, c: 0.5, x0: 0.1, n_substeps: 10}
energy: {stored: E_stored, dissipated: E_dissipated}
ports:
  flange: {kind: LinearMechanicalPort, effort: F, flow: v, energy: E_port}
