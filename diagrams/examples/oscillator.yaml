# A mass-spring-damper FMU bonded to a native spring-damper to ground.
# The bond carries force one way and velocity the other; its power is metered.
description: FMU mass bonded to a native spring-damper; energy flows between them
time: {start: 0.0, stop: 5.0, step: 0.0005}
blocks:
  plant:
    use: ../parts/msd_plant.yaml        # the FMU with its power port, from a part file
    parameters: {k: 0.0, c: 0.0, x0: 0.0, v0: 0.5}
  coupling:
    type: SpringDamper
    parameters: {k: 400.0, c: 0.8}
bonds:
  - between: [plant.flange, coupling.flange]
    name: plant_coupling
