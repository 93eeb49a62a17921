"""A small closed-loop harness for the actuator tests: a crane, three nodes, a minimal
coordinator that sends SYNC and CMD_n each cycle, and direct frame delivery (every
frame to every other participant, in arbitration order within a window)."""

from __future__ import annotations

import bisect
import math
import random
from collections.abc import Callable, Sequence

import numpy as np

from ftcnet.actuator import NodeConfig, SimulatedDriver, SmartActuator
from ftcnet.fieldbus import Codec
from ftcnet.fieldbus.e2e import E2ESender
from ftcnet.fieldbus.enums import FaultClass, Mode
from ftcnet.fieldbus.frame import Frame
from ftcnet.plant import Crane, CraneParams
from ftcnet.plant.sensor import Compensation, IRSensor


class GaussianLengthSensor:
    """Stand-in rope sensor: the true length plus seeded Gaussian noise, in mm."""

    def __init__(self, noise_mm: float, seed: int) -> None:
        self.noise_mm = noise_mm
        self._rng = np.random.default_rng(seed)

    def read_counts(self, length_mm: float) -> float:
        return length_mm + self.noise_mm * float(self._rng.standard_normal())

    def length_mm(self, counts: float) -> float:
        return counts


def square_reference(low: float, high: float, half_period_s: float) -> Callable[[float], float]:
    def ref(t: float) -> float:
        return high if int(t / half_period_s) % 2 == 1 else low
    return ref


def ramped_square(low: float, high: float, period_s: float, rate_mm_s: float,
                  start_s: float = 0.0) -> Callable[[float], float]:
    """A square wave between ``low`` and ``high`` whose edges are ramps at ``rate``
    (the shape of the shipped scenarios' reference)."""
    ramp = (high - low) / rate_mm_s

    def ref(t: float) -> float:
        if t < start_s:
            return low
        ph = (t - start_s) % period_s
        half = 0.5 * period_s
        if ph < half:
            return min(high, low + rate_mm_s * ph) if ph < ramp else high
        ph -= half
        return max(low, high - rate_mm_s * ph) if ph < ramp else low
    return ref


def random_steps(seed: int, duration_s: float) -> Callable[[float], float]:
    """Steps to random lengths in 250-1200 mm every 4-20 s (seeded), from 400 mm."""
    rnd = random.Random(seed)
    times = [0.0]
    levels = [400.0]
    while times[-1] < duration_s:
        times.append(times[-1] + rnd.uniform(4.0, 20.0))
        levels.append(rnd.uniform(250.0, 1200.0))

    def ref(t: float) -> float:
        return levels[bisect.bisect_right(times, t) - 1]
    return ref


class Rig:
    """Crane + drivers + nodes + a scripted coordinator."""

    def __init__(
        self,
        *,
        configs: Sequence[NodeConfig] | NodeConfig | None = None,
        faults: Sequence[object] = (),
        seed: int = 1,
        noise_mm: float = 1.0,
        spread_pct: float = 2.0,
        measure_current: bool = True,
        encoder: bool = True,
        initial_mm: float = 400.0,
        sensor_factory: Callable[[int], object] | None = None,
        ir_noise_v: float | None = None,
        sync_loss: float = 0.0,
    ) -> None:
        """``ir_noise_v`` set: the plant's IR sensor (GP2Y0A02YK curve, 12-bit ADC, that
        rms voltage noise) with its calibrated polynomial compensation; else a Gaussian
        stand-in of ``noise_mm``. ``sync_loss``: the probability that a cycle's SYNC is
        lost (seeded, its own generator; no node runs that cycle, the voltages are
        held)."""
        self.codec = Codec()
        self.crane = Crane(CraneParams(spread=spread_pct / 100.0), seed=seed)
        self.crane.reset(length_mm=np.full(3, initial_mm))
        for f in faults:
            self.crane.add_fault(f)
        if configs is None:
            configs = NodeConfig()
        if isinstance(configs, NodeConfig):
            configs = [configs] * 3
        self.drivers = []
        self.nodes = []
        for i in range(3):
            comp = None
            if sensor_factory is not None:
                sensor = sensor_factory(i)
            elif ir_noise_v is not None:
                sensor = IRSensor(noise_v=ir_noise_v, seed=seed * 10 + i)
                comp = Compensation.calibrate(sensor)
            else:
                sensor = GaussianLengthSensor(noise_mm, seed * 10 + i)
            d = SimulatedDriver(self.crane, index=i, sensor=sensor, compensation=comp,
                                measure_current=measure_current, encoder=encoder,
                                seed=seed * 10 + i)
            self.drivers.append(d)
            self.nodes.append(SmartActuator(i + 1, d, configs[i], self.codec))
        self.e2e = E2ESender()
        self.t = 0.0
        self.cycle = 0
        self.period = configs[0].period_s
        self.mode = Mode.RUN
        self.faulty_node = 0
        self.fault_class = FaultClass.HEALTHY
        self.iteration = 0
        self._outboxes: list[list[Frame]] = [[], [], []]
        self._last_cmd: tuple[object, ...] | None = None
        self.cmd_every = 1  # the coordinator sends every CMD every cycle (the watchdog)
        self.sent: list[list[Frame]] = [[], [], []]
        self.keep_frames = False
        self.sync_loss = sync_loss
        self._sync_rng = random.Random(1000 + seed)
        self.syncs_lost = 0

    def cmd(self, node: int, ref: float, t: float = 0.0) -> Frame:
        return self.codec.encode("CMD", node, {
            "reference_mm": ref, "mode": self.mode, "faulty_node": self.faulty_node,
            "fault_class": self.fault_class, "iteration": self.iteration,
            "faulty_mask": 0, "sto": 0, "brake": 0,
        }, e2e=self.e2e, timestamp=t)

    def step(self, ref: float) -> None:
        """One period: last period's node frames, SYNC, CMD_n (when it changed, and
        every ``cmd_every`` cycles), to every node but the sender; then the crane."""
        t = self.t
        sync = self.codec.encode("SYNC", None, {"cycle": self.cycle % 65536})
        key = (ref, self.mode, self.faulty_node, self.fault_class, self.iteration)
        cmds: list[Frame] = []
        if key != self._last_cmd or self.cycle % self.cmd_every == 0:
            cmds = [self.cmd(n, ref, t) for n in (1, 2, 3)]  # sent in this period
            self._last_cmd = key
        lost = self.sync_loss > 0.0 and self._sync_rng.random() < self.sync_loss
        self.syncs_lost += lost
        outboxes: list[list[Frame]] = []
        for k, node in enumerate(self.nodes):
            out: list[Frame] = []
            for j, box in enumerate(self._outboxes):
                if j != k:
                    for f in box:
                        out.extend(node.handle(f, t))
            if not lost:
                out.extend(node.handle(sync, t))
            for f in cmds:
                out.extend(node.handle(f, t))
            if self.keep_frames:
                self.sent[k].extend(out)
            outboxes.append(out)
        self._outboxes = outboxes
        self.crane.step(t, self.period, np.array([d.voltage_v for d in self.drivers]))
        self.cycle += 1
        self.t = self.cycle * self.period

    def run(self, duration_s: float, ref: Callable[[float], float],
            each: Callable[[Rig], None] | None = None) -> None:
        for _ in range(round(duration_s / self.period)):
            self.step(ref(self.t))
            if each is not None:
                each(self)


def finite(x: float) -> bool:
    return math.isfinite(x)
