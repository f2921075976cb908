"""Config errors on the built-in scenario name the user's --set (issue 22, item 9)."""

from __future__ import annotations

import os
import subprocess
import sys


def test_builtin_config_error_names_the_set_not_the_cache_file(tmp_path):
    """Issue 22: a bad --set on the built-in scenario names the --set, not builtin-v*/..."""
    env = {**os.environ, "SUMO_RIDEPOOL_CACHE": str(tmp_path / "cache")}
    for sets, start in (
        (["anticipation.technique=rewards", "dispatcher.name=greedy"],
         "error: --set anticipation.technique=rewards: "),
        (["fleet.placement=file"], "error: the built-in scenario: fleet.placement_file"),
    ):
        args = [sys.executable, "-m", "sumo_ridepool", "--quiet"]
        for s in sets:
            args += ["--set", s]
        proc = subprocess.run(args, env=env, capture_output=True, text=True, timeout=300,
                              check=False, cwd=tmp_path)
        assert proc.returncode == 2
        line = proc.stderr.strip().splitlines()[-1]
        assert line.startswith(start), line
        assert "builtin-v" not in line
