"""Collisions along a flow's path: exact detection (:mod:`.detect`) and repair (:mod:`.repair`).

The paper's own open problem (its conclusion): rotational flows are not guaranteed to be
diffeomorphic, so two parts of the shape can meet on the way. :func:`find_collisions` finds the
first time t* at which that happens, exactly (no sampling), with the elements involved and where;
:func:`repair` returns a flow with the same ends that avoids it. See docs/collisions.md.
"""

from .bounds import motion_bounds
from .detect import CollisionReport, Contact, find_collisions, static_contacts
from .repair import RepairError, RepairInfo, repair
from .trajectory import Trajectory, trajectory_of

__all__ = ["find_collisions", "repair", "RepairError", "RepairInfo", "CollisionReport", "Contact", "static_contacts", "motion_bounds", "Trajectory",
           "trajectory_of"]
