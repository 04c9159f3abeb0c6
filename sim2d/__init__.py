"""sim2d: planar Pymunk worlds where TeleoR tasks run, are disturbed, and are tested
(docs/sim.md).

One module per world: ``two_arm`` (two arms, three tables), ``one_arm`` (one arm, one
table) and ``bottles`` (a mobile robot collecting bottles); the two arm worlds share the
physics of ``world`` (tables, blocks, arms), ``arm`` (a gripper and its actions, which
sees the world through a protocol) and ``perception`` (the blocks' coherent perception),
laid out by ``geometry``.  Shared by every world: ``profiles`` (vocabularies: percept
facts as terms, actions decoded to controls), ``percepts`` (the sensor), ``layouts``
(reading a layout file), ``interface`` (the robot interface and the run loop: stop when
done, stuck detection, the summary), ``render`` (frames and GIFs), ``checks`` (what is
checked before a run), ``worlds`` (the list of worlds), ``scenarios`` (two-arm
layouts), ``goals`` and ``status`` (the live status), ``runner`` (``teleor run``),
``options`` and ``command`` (its arguments, contributed to the CLI through the
``teleor.commands`` entry point).  No module imports one above it
(tests/sim/test_layering.py).
"""
