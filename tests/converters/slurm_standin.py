"""A stand-in Slurm for the tests: `sbatch`, `srun` and `scontrol` on PATH that run datatrove's generated job
scripts on this machine, so the real `SlurmPipelineExecutor` path (job arrays, `--export`, dependency
chaining into the merge job) runs end to end.

`sbatch` runs a job at once, each array task in turn, and records it (`job_<id>.json` in the state folder);
a job whose `afterok` dependency did not succeed is recorded as never run, as Slurm would leave it pending.
With `KILL_TASK` set to an array index, that task of the next array job is killed before it starts (a time
limit, a lost node): exit 137, nothing written.
"""

from __future__ import annotations

import json
import stat
import sys
from pathlib import Path

KILL_TASK = "STANDIN_SLURM_KILL_TASK"

SBATCH = r"""#!{python}
import json, os, re, subprocess, sys
from pathlib import Path

state = Path({state!r})
*options, script = sys.argv[1:]
text = Path(script).read_text()
directives = dict(re.findall(r"^#SBATCH --([\w-]+)=?(.*)$", text, re.M))
given = dict(o[2:].split("=", 1) for o in options)
job_id = len(list(state.glob("job_*.json"))) + 1
runs = True
for dependency in filter(None, given.get("dependency", "").split(",")):
    kind, *ids = dependency.split(":")
    for other in ids:
        record = json.loads((state / f"job_{{other}}.json").read_text())
        runs = runs and (record["succeeded"] if kind == "afterok" else record["ran"])
env = dict(os.environ, SLURM_JOB_ID=str(job_id), SLURM_NODELIST="localhost")
for pair in given.get("export", "ALL").split(",")[1:]:
    key, value = pair.split("=", 1)
    env[key] = value
first, last = map(int, directives["array"].split("%")[0].split("-"))
codes = []
kill = os.environ.get({kill!r})
for task in range(first, last + 1) if runs else ():
    if str(task) == kill:
        codes.append(137)
        continue
    log = directives["output"].replace("%A", str(job_id)).replace("%a", str(task))
    with open(log, "w") as out:
        codes.append(subprocess.run(["bash", script], env=dict(env, SLURM_ARRAY_TASK_ID=str(task)),
                                    stdout=out, stderr=subprocess.STDOUT).returncode)
record = {{"id": job_id, "name": directives.get("job-name"), "dependency": given.get("dependency", ""),
          "merges_stats": "merge_stats " in text, "tasks": last - first + 1, "ran": runs,
          "succeeded": runs and not any(codes), "codes": codes}}
(state / f"job_{{job_id}}.json").write_text(json.dumps(record))
print(f"Submitted batch job {{job_id}}")
"""

SRUN = """#!/bin/bash
# stand-in srun: drop the options, run the command once
while [[ "$1" == -* ]]; do case "$1" in -n|-N) shift 2 ;; *) shift ;; esac; done
exec "$@"
"""

SCONTROL = """#!/bin/bash
# stand-in scontrol: this machine is the only node
[[ "$1 $2" == "show hostnames" ]] && echo localhost
exit 0
"""


def install(bin_dir: Path, state: Path) -> None:
    """Write the stand-ins into `bin_dir` (put it first on PATH); jobs are recorded in `state`."""
    bin_dir.mkdir(parents=True, exist_ok=True)
    state.mkdir(parents=True, exist_ok=True)
    scripts = {
        "sbatch": SBATCH.format(python=sys.executable, state=str(state), kill=KILL_TASK),
        "srun": SRUN,
        "scontrol": SCONTROL,
    }
    for name, text in scripts.items():
        path = bin_dir / name
        path.write_text(text)
        path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)


def jobs(state: Path) -> list[dict]:
    """The recorded jobs in submission order, without datatrove's stats-merging jobs."""
    records = sorted((json.loads(p.read_text()) for p in state.glob("job_*.json")), key=lambda j: j["id"])
    return [r for r in records if not r["merges_stats"]]
