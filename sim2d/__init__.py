"""sim2d: a planar Pymunk world with two arms and three tables, where TeleoR tower tasks
run, are disturbed, and are tested (docs/sim.md).

``world`` builds the space, ``arm`` moves the grippers, ``percepts`` reads facts off the
physics, ``interface`` is the RobotInterface and run loop, ``render`` draws frames and
GIFs, ``scenarios`` holds layouts, ``runner`` is ``teleor run``.
"""
