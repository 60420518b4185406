"""The device-side equilibrium test: a fixed-point energy total and the plateau rule, against numpy."""

import numpy as np
import pytest
import warp as wp
from warpgrid.kernels.buffers import COUNT_SLOTS, SLOT_ALL
from warpgrid.kernels.convergence import FIXED_ONE, HISTORY, fixed_energy, plateau_kernel, start_kernel


@wp.kernel
def _sum_kernel(node_energy: wp.array(dtype=float), movers: wp.array(dtype=wp.int32),
                counts: wp.array(dtype=wp.int32), inv_r2: float, total: wp.array(dtype=wp.int64)):
    """The movers' energies into the fixed-point total, as the energy and commit kernels add them."""
    t = wp.tid()
    if t < counts[SLOT_ALL]:
        wp.atomic_add(total, 0, fixed_energy(node_energy[movers[t]], inv_r2))


def energy_sum(device, energies, movers, r2):
    counts = np.zeros(COUNT_SLOTS, np.int32)
    counts[int(SLOT_ALL)] = len(movers)
    total = wp.zeros(1, dtype=wp.int64, device=device)
    padded = np.concatenate([movers, np.zeros(5, np.int32)])
    wp.launch(_sum_kernel, dim=len(padded), device=device,
              inputs=[wp.array(energies, dtype=float, device=device), wp.array(padded, dtype=wp.int32, device=device),
                      wp.array(counts, dtype=wp.int32, device=device), 1.0 / r2],
              outputs=[total])
    return total


def test_the_fixed_point_total_is_the_numpy_sum(device):
    rng = np.random.default_rng(0)
    energies = (rng.random(500) ** 4 * 0.3).astype(np.float32)
    movers = rng.choice(500, 200, replace=False).astype(np.int32)
    r2 = 4.0
    total = energy_sum(device, energies, movers, r2).numpy()[0]
    expected = np.sum(np.floor(energies[movers].astype(np.float64) / np.float32(r2) * float(FIXED_ONE)))
    assert abs(total - expected) <= len(movers)  # each term rounds once, in float32
    np.testing.assert_allclose(total / float(FIXED_ONE) * r2, energies[movers].astype(np.float64).sum(), rtol=1e-6)


def test_the_fixed_point_total_does_not_depend_on_the_order(device):
    rng = np.random.default_rng(1)
    energies = rng.random(300).astype(np.float32)
    movers = np.arange(300, dtype=np.int32)
    a = energy_sum(device, energies, movers, 1.0).numpy()[0]
    b = energy_sum(device, energies, movers[::-1].copy(), 1.0).numpy()[0]
    assert a == b


class Loop:
    """The start and plateau kernels on a sequence of energies fed through `total`."""

    def __init__(self, device, floor=0.0):
        self.d = device
        self.total = wp.zeros(1, dtype=wp.int64, device=device)
        self.floor = wp.array([floor], dtype=wp.float64, device=device)
        self.iteration = wp.zeros(1, dtype=wp.int32, device=device)
        self.active = wp.zeros(1, dtype=wp.int32, device=device)
        self.history = wp.zeros(int(HISTORY), dtype=wp.float64, device=device)
        self.status = wp.zeros(6, dtype=wp.float64, device=device)
        self.rebuild = wp.zeros(1, dtype=wp.int32, device=device)
        self.keep_going = wp.zeros(1, dtype=wp.int32, device=device)

    def feed(self, e):
        self.total.assign(np.array([int(e * float(FIXED_ONE))], dtype=np.int64))

    def start(self, e):
        self.feed(e)
        wp.launch(start_kernel, dim=1, device=self.d, inputs=[self.total, self.floor, 1.0],
                  outputs=[self.iteration, self.history, self.status, self.keep_going, self.active])
        return bool(self.keep_going.numpy()[0])

    def step(self, e, active=1, lag=3, tolerance=0.01, max_iterations=100, rebuild=0):
        self.feed(e)
        self.active.assign(np.array([active], dtype=np.int32))
        self.rebuild.assign(np.array([rebuild], dtype=np.int32))
        wp.launch(plateau_kernel, dim=1, device=self.d,
                  inputs=[self.total, self.active, self.rebuild, self.floor, 1.0, lag, tolerance, max_iterations],
                  outputs=[self.iteration, self.history, self.status, self.keep_going])
        return bool(self.keep_going.numpy()[0])


def plateau_reference(energies, lag, tolerance):
    """Iterations until e[t - lag] - e[t] <= tolerance * e[t - lag] (energies[0] is the start)."""
    for t in range(1, len(energies)):
        if t >= lag and energies[t - lag] - energies[t] <= tolerance * energies[t - lag]:
            return t
    return None


@pytest.mark.parametrize("rate", [0.5, 0.9, 0.99])
def test_plateau_stops_where_the_numpy_rule_does(device, rate):
    energies = 1.0 * rate ** np.arange(2000) + 0.05
    expected = plateau_reference(energies, lag=3, tolerance=0.01)
    assert expected is not None
    loop = Loop(device)
    assert loop.start(energies[0])
    t = 0
    while True:
        t += 1
        if not loop.step(energies[t], max_iterations=10**6):
            break
    assert t == expected
    iterations, e_start, e_end, converged, _, finished = loop.status.numpy()
    assert (iterations, converged, finished) == (t, 1.0, 1.0)
    np.testing.assert_allclose([e_start, e_end], [energies[0], energies[t]], rtol=1e-9)


def test_loop_ends_when_no_mover_is_active_at_the_floor_or_the_cap(device):
    loop = Loop(device)
    loop.start(1.0)
    assert loop.step(0.5, active=3) and not loop.step(0.25, active=0)
    assert loop.status.numpy()[3] == 1.0  # converged: everyone at rest
    loop = Loop(device, floor=0.1)
    assert not loop.start(0.05)  # below the floor before it starts
    loop = Loop(device)
    loop.start(1.0)
    for t in range(1, 5):
        going = loop.step(1.0 - 0.2 * t, max_iterations=4, lag=50)
    assert not going and loop.status.numpy()[3] == 0.0  # the cap: not converged
    assert loop.status.numpy()[4] == 4  # node-iterations: one active mover in each of 4
    assert loop.status.numpy()[5] == 1.0  # finished


def test_loop_pauses_for_new_neighbour_lists_without_finishing(device):
    loop = Loop(device)
    loop.start(1.0)
    assert not loop.step(0.5, rebuild=1)  # paused
    assert loop.status.numpy()[5] == 0.0 and loop.status.numpy()[3] == 0.0
    loop.keep_going.fill_(1)
    assert loop.step(0.3)  # goes on where it stopped
    assert loop.status.numpy()[0] == 2
