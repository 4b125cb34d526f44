"""PEFC-FA's probing re-test (``fault_aware.retest_probe``): a latched thruster is re-tested by a
small square wave of command that the other thrusters make up for, and re-admitted only if the
identification then finds it working (docs/pefc_fa.md, "The probing re-test")."""

import numpy as np
import pytest
import tomlkit
from support import assert_check_and_run_refuse

from marine_ftc.campaign import set_path
from marine_ftc.config.toml_io import to_toml
from marine_ftc.scenario import builtin_scenario, validate_scenario
from marine_ftc.simulate import simulate

PROBE = "controller.pefc_fa.fault_aware.retest_probe"
PERIOD = 10.0  # retest_period's default, s
PROBE_TIME = 1.0  # retest_probe_time's default, s


def _paper(**over):
    d = builtin_scenario("paper").model_dump(mode="json")
    for k, v in over.items():
        set_path(d, k, v)
    return validate_scenario(d)


def _stuck_then_back(**over):
    """The paper's faults, but thruster 3's stuck fault ends at 55 s (healthy again)."""
    faults = builtin_scenario("paper").model_dump(mode="json")["faults"]
    faults[2]["end"] = 55.0
    return _paper(**{"simulation.duration": 90.0, "faults": faults, **over})


def _probe_windows(t, latched, command, amplitude):
    """Samples where the latched thruster is commanded the probe (+-amplitude)."""
    return (latched == 1.0) & (np.abs(np.abs(command) - amplitude) < 1e-6)


def test_a_probe_commands_the_latched_thruster_a_square_wave_and_nothing_else():
    # paper: thruster 3 stuck from 40 s (latched at ~43 s); with the probe, each re-test
    # commands it +-30 N for 1 s, and 0 otherwise while it stays latched
    amplitude = 30.0
    ds = simulate(_paper(**{"simulation.duration": 80.0, PROBE: amplitude}),
                  controller="pefc-fa").dataset
    t = ds["time"].values
    lat = ds["diag_latched_3"].values
    cmd = ds["command"].values[:, 2]
    probing = _probe_windows(t, lat, cmd, amplitude)
    assert probing.any()
    assert np.all(cmd[(lat == 1.0) & ~probing] == 0.0)  # latched and not probed: 0
    first = t[probing][0]
    window = probing & (t < first + PROBE_TIME + 0.05)
    assert t[window][-1] - first == pytest.approx(PROBE_TIME - 0.01, abs=0.02)  # 1 s of probe
    signs = np.sign(cmd[window])
    flips = int(np.count_nonzero(np.diff(signs)))
    assert flips == 3  # four quarters: +, -, +, -
    assert signs[0] > 0
    # the probe starts a re-test period after the latch
    latched_at = t[np.flatnonzero(np.diff(lat) > 0)[0] + 1]
    assert first == pytest.approx(latched_at + PERIOD, abs=0.02)


def test_a_recovered_thruster_is_readmitted_after_its_probe_and_used_again():
    res = simulate(_stuck_then_back(**{PROBE: 30.0}), controller="pefc-fa")
    ds = res.dataset
    t = ds["time"].values
    lat = ds["diag_latched_3"].values
    assert lat[(t > 45) & (t < 50)].min() == 1.0  # stuck: latched
    # healthy from 55 s: re-admitted by the first probe after that, within a period and a probe
    assert np.all(lat[t > 55.0 + PERIOD + PROBE_TIME] == 0.0)
    assert ds["diag_zeta_id_3"].values[t > 75].mean() > 0.8
    assert np.abs(ds["command"].values[t > 75, 2]).mean() > 20.0  # used again
    assert res.metrics["rms_position_error_steady"] < 0.1


def test_a_probe_that_finds_the_thruster_dead_keeps_it_latched_with_no_full_readmission():
    # with the probe, the stuck thruster is never commanded more than the probe while latched,
    # and it is latched (or probed) for most of the run after the latch; on trust, each re-test
    # hands it a full share of the thrust until it is latched again
    amplitude = 30.0
    on_trust = simulate(_paper(**{"simulation.duration": 80.0, PROBE: 0.0}),
                        controller="pefc-fa").dataset
    probed = simulate(_paper(**{"simulation.duration": 80.0, PROBE: amplitude}),
                      controller="pefc-fa").dataset
    t = probed["time"].values
    late = t > 45
    share = {name: float(ds["diag_latched_3"].values[late].mean())
             for name, ds in (("trust", on_trust), ("probe", probed))}
    assert share["probe"] > share["trust"]
    lat = probed["diag_latched_3"].values
    assert np.all(np.abs(probed["command"].values[(lat == 1.0), 2]) <= amplitude + 1e-9)


def test_without_the_retest_the_probe_changes_nothing():
    # the probe is how a re-test tests: with latch_retest off the latch is permanent either way
    over = {"simulation.duration": 70.0, "controller.pefc_fa.fault_aware.latch_retest": False}
    a = simulate(_paper(**{**over, PROBE: 0.0}), controller="pefc-fa").dataset
    b = simulate(_paper(**{**over, PROBE: 30.0}), controller="pefc-fa").dataset
    t = a["time"].values
    assert a["diag_latched_3"].values[t > 45].min() == 1.0
    for name in ("x", "y", "psi", "command", "thrust_applied"):
        np.testing.assert_array_equal(a[name].values, b[name].values)


def test_the_probe_changes_nothing_while_no_thruster_is_latched():
    over = {"simulation.duration": 30.0, "faults": []}
    a = simulate(_paper(**{**over, PROBE: 0.0}), controller="pefc-fa").dataset
    b = simulate(_paper(**{**over, PROBE: 30.0}), controller="pefc-fa").dataset
    assert np.all(a["diag_latched_3"].values == 0.0)
    for name in ("x", "y", "psi", "command", "thrust_applied"):
        np.testing.assert_array_equal(a[name].values, b[name].values)


@pytest.mark.parametrize(
    ("over", "field"),
    [
        ({PROBE: 30.0, "controller.pefc_fa.fault_aware.retest_probe_time": 0.02}, "retest_probe_time"),
        ({PROBE: 30.0, "controller.pefc_fa.fault_aware.retest_probe_level": 0.01}, "retest_probe_level"),
        ({PROBE: -1.0}, "retest_probe"),
    ],
)
def test_check_and_run_refuse_a_probe_that_cannot_work(tmp_path, over, field):
    d = tomlkit.parse(to_toml(builtin_scenario("calm"))).unwrap()
    d["simulation"].update(duration=2.0, transient=0.0)
    d["controller"]["name"] = "pefc-fa"
    for k, v in over.items():
        set_path(d, k, v)
    assert_check_and_run_refuse(tmp_path, d, f"controller.pefc_fa.fault_aware.{field}")


def test_a_probe_left_running_by_a_readmission_elsewhere_is_dropped():
    # a fallback's restart clears every latch mid-probe: the thruster's probe must not resume,
    # with its old count, at its next latch
    from support import field_start, packed_pefc_fa

    from marine_ftc.controllers.pefc.fault_aware_stages import effective_zeta, probe_value
    from marine_ftc.controllers.pefc.layout import PEFC_STATE

    S = PEFC_STATE.Index
    p, s = packed_pefc_fa(retest_probe=30.0)
    left, latched = field_start(s, S.probe_left), field_start(s, S.latched)
    s[latched + 2] = 1.0
    s[left + 2] = 40.0  # thruster 3 latched and probing
    assert probe_value(p, s, 2) != 0.0
    zeta_eff = np.ones(4)
    effective_zeta(p, s, zeta_eff)
    assert s[left + 2] == 39.0 and zeta_eff[2] == 0.0  # counting down, still out of the allocation
    s[latched + 2] = 0.0  # re-admitted by a restart
    effective_zeta(p, s, zeta_eff)
    assert s[left + 2] == 0.0
    s[latched + 2] = 1.0  # latched again: no probe until a re-test period has passed
    assert probe_value(p, s, 2) == 0.0
