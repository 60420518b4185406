"""When a front is in equilibrium: a deterministic energy total and the plateau test, on the device.

The movers' total energy is kept as a 64-bit fixed-point sum (:func:`fixed_energy`; integer atomics
add in any order to the same total, unlike float atomics on a GPU), so the same seed gives the same
iterations and the same grid on a device. A round's energy kernel adds every mover's, and each
commit the change of the movers it settles, so after every iteration the total is the sum of the
movers' energies without a pass over them. One thread then compares the total with the one `lag`
iterations earlier and ends the loop (``keep_going[0] = 0``) at a plateau, when no mover is active,
or at the cap.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

HISTORY = wp.constant(64)  # energies kept for the plateau test; lag must be below this
FIXED_ONE = wp.constant(1099511627776.0)  # 2^40: fixed-point units per R^2 of energy
FIXED_CAP = wp.constant(1.0e6)  # per-node energies are clamped here [R^2] so the int64 sum cannot overflow


@wp.func
def fixed_energy(e: float, inv_r2: float) -> wp.int64:
    """A node's energy e [m^2] in the total's fixed point: units of R^2 / 2^40, clamped at FIXED_CAP."""
    return wp.int64(wp.min(e * inv_r2, FIXED_CAP) * FIXED_ONE)


@wp.kernel
def start_kernel(
    total: wp.array(dtype=wp.int64),
    floor: wp.array(dtype=wp.float64),
    r2: float,
    # outputs
    iteration: wp.array(dtype=wp.int32),
    history: wp.array(dtype=wp.float64),
    status: wp.array(dtype=wp.float64),
    keep_going: wp.array(dtype=wp.int32),
    active: wp.array(dtype=wp.int32),
):
    """Start a round: iteration 0, the starting energy [m^2] (the movers' total) in history and
    status; a round already below the energy floor [m^2] is done before it starts."""
    e = wp.float64(total[0]) / wp.float64(FIXED_ONE) * wp.float64(r2)
    iteration[0] = 0
    active[0] = 0
    history[0] = e
    status[0] = wp.float64(0.0)  # iterations
    status[1] = e  # energy at the start
    status[2] = e  # energy at the end
    status[3] = wp.float64(0.0)  # converged
    status[4] = wp.float64(0.0)  # node-iterations: active movers summed over iterations
    status[5] = wp.float64(0.0)  # finished: converged or at the cap (else paused, or running)
    keep_going[0] = 1
    if e <= floor[0]:
        status[3] = wp.float64(1.0)
        status[5] = wp.float64(1.0)
        keep_going[0] = 0


@wp.kernel
def plateau_kernel(
    total: wp.array(dtype=wp.int64),
    active: wp.array(dtype=wp.int32),
    rebuild: wp.array(dtype=wp.int32),
    floor: wp.array(dtype=wp.float64),
    r2: float,
    lag: int,
    tolerance: float,
    max_iterations: int,
    # outputs
    iteration: wp.array(dtype=wp.int32),
    history: wp.array(dtype=wp.float64),
    status: wp.array(dtype=wp.float64),
    keep_going: wp.array(dtype=wp.int32),
):
    """After an iteration: record its energy and stop at equilibrium (the energy dropped by less
    than `tolerance` of itself over the last `lag` iterations, or is below `floor` [m^2]), when
    no mover was active, or at `max_iterations` (``status[5] = 1``: finished); else pause when a
    node asked for new neighbour lists (``rebuild[0]``), for the host to build them."""
    e = wp.float64(total[0]) / wp.float64(FIXED_ONE) * wp.float64(r2)
    it = iteration[0] + 1
    iteration[0] = it
    history[it % HISTORY] = e
    done = e <= floor[0] or active[0] == 0
    if it >= lag:
        before = history[(it - lag) % HISTORY]
        if before - e <= wp.float64(tolerance) * before:
            done = True
    status[4] = status[4] + wp.float64(active[0])
    active[0] = 0
    status[0] = wp.float64(it)
    status[2] = e
    if done:
        status[3] = wp.float64(1.0)
        status[5] = wp.float64(1.0)
        keep_going[0] = 0
    elif it >= max_iterations:
        status[5] = wp.float64(1.0)
        keep_going[0] = 0
    elif rebuild[0] != 0:
        keep_going[0] = 0
