"""Unsteady aerodynamics: generalised aerodynamic force tables Q(ik)."""

from flutter_env.aero.tables import AeroTables

__all__ = ["AeroTables"]
