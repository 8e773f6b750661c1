"""Diagrams: YAML loading with locations, includes, overrides and schema checks."""
