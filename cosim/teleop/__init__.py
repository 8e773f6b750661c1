"""The Lee & Li passive bilateral controller: decomposition, PVFC, potentials, flywheels."""
