"""Which driver steps a batch, the threaded or the serial one: the faster, by their step times.

A parallel region waits for its slowest thread. On a machine shared with other busy processes
one of numba's threads is often off its core, and the threaded step
(:func:`heave_gym.envs._compiled.env_step_blocks`) then takes longer than the serial one
(:func:`~heave_gym.envs._compiled.env_step`): on two cores beside other work it measured half
the serial speed (``benchmarks/throughput.py --part loaded``). Both drivers give the same bits
(the rows are independent), so the choice is one of speed only, and :class:`DriverChoice`
makes it from the step times: it times each step of the driver in use and, now and then, a
few steps of the other one, and keeps the faster. A probe that confirms the choice doubles the
wait before the next (from :data:`FIRST_PERIOD` up to :data:`LONGEST_PERIOD` steps), so on a
steady machine the probes cost 0.5–2 % of the time; a change of load shows in the chosen
driver's own step time (:data:`CHANGE`) and brings the next probe forward, so that it is
followed within about :data:`FIRST_PERIOD` steps. At most one probe per :data:`FIRST_PERIOD`
steps bounds their cost on a machine whose load keeps changing: with the other driver twice as
slow, 8 of 108 steps take twice as long, 7 %.
"""

from __future__ import annotations

import statistics
from collections import deque
from collections.abc import Sequence

__all__ = [
    "CHANGE",
    "FIRST_PERIOD",
    "LONGEST_PERIOD",
    "PROBE_STEPS",
    "SWITCH_MARGIN",
    "DriverChoice",
    "typical_step",
]

PROBE_STEPS = 8
"""Steps of each driver compared at a probe: the chosen driver's last this many against as
many of the other's, each by :func:`typical_step`."""
FIRST_PERIOD = 100
"""Steps of the chosen driver before the second probe (the first comes after
:data:`PROBE_STEPS`), after each switch, and at least between two probes."""
LONGEST_PERIOD = {True: 1600, False: 400}
"""Longest wait between probes, in steps of the chosen driver, threaded (True) or serial: with
the threaded driver chosen, ≈ 2.7 s of N = 256 hydraulic rows at 150 000 env-steps/s, where a
probe's eight serial steps at twice the time cost 0.5 %; with the serial one chosen (the
machine was loaded), shorter: a core freed again does not slow the serial step, so only a probe
finds it, and eight threaded steps at twice the time then cost 2 %."""
CHANGE = 0.25
"""A probe comes early (once :data:`FIRST_PERIOD` steps have passed since the last) when the
chosen driver's mean step time over its last :data:`PROBE_STEPS` steps has moved this fraction
away from its mean at the last probe: the machine's load has changed."""
SWITCH_MARGIN = 0.03
"""The other driver's typical step time must be this fraction below the chosen one's for a
switch: two drivers within timing noise of each other are not swapped back and forth."""


def typical_step(seconds: Sequence[float]) -> float:
    """The mean step time (s): throughput is set by the mean. Not a median nor a trimmed mean:
    beside a busy process the threaded driver loses a whole time slice in one step of a few
    (one of its threads off its core), and those steps are its cost."""
    return statistics.fmean(seconds)


class DriverChoice:
    """The driver a task's next step uses where the threaded one may run (``threaded``), and
    the record of the step times it is chosen by (:meth:`record`).

    ``adaptive=False`` keeps the threaded driver always (the behaviour before this choice
    existed; ``benchmarks/throughput.py`` measures it beside the adaptive one).
    """

    def __init__(self, adaptive: bool = True) -> None:
        self.adaptive = adaptive
        self.chosen_threaded = True  # the threaded driver first: it is faster on an idle machine
        self.period = FIRST_PERIOD
        self._until_probe = PROBE_STEPS  # a first comparison early, then FIRST_PERIOD
        self._probing = 0  # steps of the other driver still to time in this probe
        self._recent: deque[float] = deque(maxlen=PROBE_STEPS)  # the chosen driver's, s
        self._probe: list[float] = []  # the other driver's in this probe, s
        self._started = {True: False, False: False}  # a driver's first step loads its code
        self._since_probe = 0  # steps of the chosen driver since the last probe
        self._baseline: float | None = None  # its mean step time at the last probe, s
        self.switches = 0

    @property
    def threaded(self) -> bool:
        """Whether the next step should use the threaded driver."""
        if not self.adaptive:
            return True
        return self.chosen_threaded != (self._probing > 0)

    def record(self, threaded: bool, seconds: float) -> None:
        """The wall time (s) of one step that used the driver ``threaded`` said."""
        if not self.adaptive:
            return
        if not self._started[threaded]:  # compiled or loaded from the cache: not its speed
            self._started[threaded] = True
            return  # not counted: the probe (or the wait for one) takes a step more
        if threaded != self.chosen_threaded:  # a probe's step
            self._probe.append(seconds)
            self._probing -= 1
            if self._probing == 0:
                self._decide()
            return
        self._recent.append(seconds)
        self._until_probe -= 1
        self._since_probe += 1
        if len(self._recent) < PROBE_STEPS:
            return
        due = self._until_probe <= 0
        if not due and self._baseline is not None and self._since_probe >= FIRST_PERIOD:
            due = abs(typical_step(self._recent) / self._baseline - 1.0) > CHANGE
        if due:
            self._probing = PROBE_STEPS
            self._probe = []

    def _decide(self) -> None:
        other = typical_step(self._probe)
        chosen = typical_step(self._recent)
        if other < (1.0 - SWITCH_MARGIN) * chosen:
            self.chosen_threaded = not self.chosen_threaded
            self.switches += 1
            self._recent = deque(self._probe, maxlen=PROBE_STEPS)  # the new choice's times
            self._baseline = other
            self.period = FIRST_PERIOD
        else:
            self._baseline = chosen
            self.period = min(2 * self.period, LONGEST_PERIOD[self.chosen_threaded])
        self._until_probe = self.period
        self._since_probe = 0
