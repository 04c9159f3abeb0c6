"""sim2d: planar Pymunk worlds where TeleoR tasks run, are disturbed, and are tested
(docs/sim.md).

One module per world: ``two_arm`` (two arms, three tables), ``one_arm`` (one arm, one
table) and ``bottles`` (a mobile robot collecting bottles); the two arm worlds share the
physics of ``world`` (tables, blocks, arms) and ``arm`` (a gripper and its actions), laid
out by ``geometry``.  Shared by every world: ``profiles`` (vocabularies), ``percepts``
(the sensor, and the blocks' coherent perception), ``interface`` (the robot interface and
the run loop: stop when done, stuck detection, the summary), ``render`` (frames and
GIFs), ``checks`` (what is checked before a run), ``worlds`` (the list of worlds),
``scenarios`` (two-arm layouts), ``runner`` (``teleor run``).
"""
