"""The world model: one Pinocchio model + coal geometry of robots, objects and obstacles."""

from taskc.world.world import GripperInfo, HandleInfo, ObjectInfo, World, WorldData, build_world

__all__ = ["GripperInfo", "HandleInfo", "ObjectInfo", "World", "WorldData", "build_world"]
