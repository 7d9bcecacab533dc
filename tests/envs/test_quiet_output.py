"""Building and resetting a GR-1 env prints none of robosuite's per-reset controller warnings."""

from __future__ import annotations

import logging

from lerobot_index.envs.dex_sim import DexSim, SimConfig


def test_an_env_build_and_its_resets_log_no_missing_controller_part_warning(caplog):
    with caplog.at_level(logging.WARNING, logger="robosuite_logs"):
        sim = DexSim(SimConfig(task="Lift", hand="fdh6"))
        sim.env.reset()
        sim.env.reset()
    sim.env.close()
    assert not [r for r in caplog.records if "does not have this component" in r.getMessage()]
