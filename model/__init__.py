"""Symbolic model of a planetary gearbox with its planet bearings (sympy)."""

from .assembly import Derived, System, TableInfo
from .component import Component, Connection, Load, ModelError, Output
from .features import FaultSite, kind_names
from .frame import CarrierFrame
from .planetary import ModelOptions, build, equal_spacing, expected_dof

__all__ = ["CarrierFrame", "Component", "Connection", "Derived", "FaultSite", "Load",
           "ModelError", "ModelOptions", "Output", "System", "TableInfo", "build",
           "equal_spacing", "expected_dof", "kind_names"]
