"""HPP peer of the planner race (see README.md)."""
