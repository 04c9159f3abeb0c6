"""The runtime's robot-action kinds come from every declaration of a key, not only the
first: a program may declare a global and a discrete action of one name (the checker
accepts it), and the action is still sent as `do`, never as a durative `start`."""

from __future__ import annotations

from teleor.lang.parser import parse_text
from teleor.runtime.evaluator import Program

SOURCE = """\
int beep := 0
discrete beep: (num)
rel ring: ()
discrete ring: ()
durative move: (num)
tel go: ()
go{
  true ~> move(1)
}
"""


def test_every_declaration_of_a_robot_action_counts() -> None:
    program = Program(parse_text(SOURCE, "<decls>").program)
    assert ("beep", 1) in program.discrete
    assert ("ring", 0) in program.discrete
    assert ("move", 1) in program.durative and ("move", 1) not in program.discrete
