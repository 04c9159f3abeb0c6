"""sim2d: the planar Pymunk two-arm, three-table world (see DESIGN.md; built in its own issue)."""
