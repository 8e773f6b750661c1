"""Writing a diagram in other tools' formats: SSP 1.0 (:mod:`cosim.export.ssp`)."""
