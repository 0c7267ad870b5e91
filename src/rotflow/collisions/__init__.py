"""Collisions along a flow's path (rotational flows need not be diffeomorphic): :func:`find_collisions` finds the first
time t* two parts meet, exactly, and :func:`repair` returns a flow with the same ends that avoids it, through constructed key shapes
(:func:`construct_path`) when no simpler candidate does (docs/collisions.md)."""

from .bounds import motion_bounds
from .construct import ConstructInfo, construct_path
from .detect import CollisionReport, Contact, find_collisions, static_contacts
from .repair import RepairError, RepairInfo, repair
from .trajectory import Trajectory, trajectory_of

__all__ = ["find_collisions", "repair", "construct_path", "ConstructInfo", "RepairError", "RepairInfo", "CollisionReport", "Contact", "static_contacts", "motion_bounds", "Trajectory",
           "trajectory_of"]
