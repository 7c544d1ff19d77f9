"""The lumped jump (docs/model.md §8 ``max_jump_m``): the rise of the shed mass above its iced
static position, and why ``max_vertical_amplitude_m`` is not it."""

import numpy as np
import pytest

from comparison.engines import MethodSpec, run
from comparison.metrics import JUMP_KEY, bare_overshoot_m, max_jump_m
from reference.scene import preset


def test_jump_by_hand():
    # z (down) from the bare equilibrium; the mass starts at its iced position z = Delta f.
    delta_f = 3.0
    z = np.array([3.0, 2.0, 0.5, -0.25, 0.75])  # rises 3.25 m: 0.25 m above its bare equilibrium
    assert max_jump_m(z, delta_f) == 3.25
    assert bare_overshoot_m({JUMP_KEY: 3.25, "sag_difference_m": delta_f}) == 0.25
    # Held down by the spacers: it rises 1.4 m and stays 1.6 m below its bare equilibrium.
    z = np.array([3.0, 2.2, 1.6, 1.9])
    assert max_jump_m(z, delta_f) == pytest.approx(1.4)
    assert bare_overshoot_m({JUMP_KEY: 1.4, "sag_difference_m": delta_f}) == pytest.approx(-1.6)


def test_jump_is_the_shed_mass_rise_and_both_engines_measure_it_alike():
    scene = preset("quad").with_({"ice.thickness": 0.03})
    ref = run(scene, MethodSpec("reference", "LSODA", {"t_end": 3.0}))
    mb = run(scene, MethodSpec("multibody", "DOPRI5", {"t_end": 3.0}))
    z = ref.trajectory.coordinates[:, ref.system.n + ref.system.shed_index]
    delta_f = ref.metrics["sag_difference_m"]
    # From the history itself: the highest point of the shed mass, counted from where it started.
    assert ref.metrics[JUMP_KEY] == pytest.approx(z[0] - z.min(), rel=1e-12)
    assert z[0] == pytest.approx(delta_f, rel=1e-12)
    # The other engine (its own integrator and coordinates) finds the same rise.
    assert mb.metrics[JUMP_KEY] == pytest.approx(ref.metrics[JUMP_KEY], rel=5e-3)
    # The spacers hold the released cable well below its bare equilibrium: the §8 vertical
    # amplitude is the start offset Delta f, not the jump.
    assert ref.metrics["max_vertical_amplitude_m"] == pytest.approx(delta_f, rel=1e-12)
    assert 0.0 < ref.metrics[JUMP_KEY] < delta_f
