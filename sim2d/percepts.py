"""The sensor that batches a world's perception into percept facts, for any world.

A :class:`Sensor` samples a world's perception at a fixed rate and may add seeded noise
(a Gaussian error on every position), latency (a batch arrives later) and dropout (each
fact of a batch is lost with some probability).  It works for every world: a world gives
its perception (``world.perception()``: the arm worlds' is ``sim2d.perception``'s
:class:`BlockPerception`, with its hysteresis) and a profile turns each scene into facts.

A batch is a list of ground terms (``teleor.logic.terms``: ``Struct`` facts whose
arguments are atoms and numbers), sorted by their program text; the run loop
(``sim2d.interface``) hands them to the agent as they are.  Only :func:`percepts` (a
fresh look, for tests and tools) and the network robot (``sim2d.serve``, whose wire
format is text) write them out.
"""

from __future__ import annotations

import random
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Protocol

from teleor.logic.terms import Struct, term_text

from sim2d.perception import BlockPerception, BlockScene, supports
from sim2d.profiles import Profile
from sim2d.worlds import profile_of

__all__ = ["BlockPerception", "BlockScene", "Perception", "Sensor", "percepts", "supports"]


_texts: dict[Struct, str] = {}


def fact_text(fact: Struct) -> str:
    """A fact's program text (the batches' sort key), remembered: most facts recur from
    one batch to the next."""
    text = _texts.get(fact)
    if text is None:
        if len(_texts) > 50_000:            # numbers in facts (bottles) make many
            _texts.clear()
        text = _texts[fact] = term_text(fact)
    return text


class Perception(Protocol):
    def scene(self, rng: random.Random | None, noise: float) -> Any: ...


def percepts(world: Any, profile: str | None = None, rng: random.Random | None = None,
             noise: float = 0.0) -> list[str]:
    """The percept facts of ``world`` now, in program syntax, sorted (one fresh look)."""
    prof = profile_of(world, profile)
    return sorted(term_text(f)
                  for f in prof.facts(world, world.perception(track=False).scene(rng, noise)))


@dataclass
class Sensor:
    """Percept batches at ``rate`` Hz, with optional seeded noise, latency and dropout.
    ``profile`` is a profile name of the world (None: the world's default)."""

    world: Any
    profile: str | None = None
    rate: float = 10.0
    noise: float = 0.0        # cm, standard deviation
    latency: float = 0.0      # s
    dropout: float = 0.0      # probability of losing each fact
    seed: int = 0
    rng: random.Random = field(init=False)
    queue: deque[tuple[float, list[Struct]]] = field(init=False, default_factory=deque)
    next_sample: float = field(init=False, default=0.0)
    samples: int = field(init=False, default=0)
    vocabulary: Profile = field(init=False)
    perception: Perception = field(init=False)

    def __post_init__(self) -> None:
        self.vocabulary = profile_of(self.world, self.profile)
        self.profile = self.vocabulary.name
        self.perception = self.world.perception()
        self.rng = random.Random(self.seed * 7919 + 1)

    def poll(self) -> list[Struct] | None:
        """The batch that arrives now, if any (call after every physics step): ground
        fact terms, sorted by their text."""
        now = self.world.time
        if now + 1e-9 >= self.next_sample:
            self.samples += 1
            self.next_sample = self.samples / self.rate
            facts = sorted(self.vocabulary.facts(self.world,
                                                 self.perception.scene(self.rng, self.noise)),
                           key=fact_text)
            if self.dropout > 0:
                facts = [f for f in facts if self.rng.random() >= self.dropout]
            self.queue.append((now + self.latency, facts))
        if self.queue and self.queue[0][0] <= now + 1e-9:
            return self.queue.popleft()[1]
        return None
