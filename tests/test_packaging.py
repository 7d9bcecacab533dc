"""The LeRobot discovery contract and the installed layout, checked from the installed metadata."""

import importlib.metadata
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DIST = "lerobot_policy_index"


def test_distribution_name_matches_lerobot_policy_discovery_prefix():
    name = importlib.metadata.distribution(DIST).metadata["Name"]
    assert name == DIST and name.startswith("lerobot_policy_")


def test_lerobot_discovery_registers_the_projects_types_in_a_fresh_interpreter():
    code = (
        "from lerobot.utils.import_utils import register_third_party_plugins\n"
        "register_third_party_plugins()\n"
        "from lerobot.processor import ProcessorStepRegistry\n"
        "import sys\n"
        "assert 'lerobot_index' in sys.modules\n"
        "print(ProcessorStepRegistry.get('index_intent_processor').__module__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("lerobot_index.intent.processor")


def test_converters_folder_is_installed_as_lerobot_index_converters():
    import lerobot_index.converters

    assert Path(lerobot_index.converters.__file__).resolve().parent == REPO / "converters"


def _packages_under(folder: Path, dotted: str) -> set[str]:
    return {".".join([dotted, *p.parent.relative_to(folder).parts]) for p in folder.rglob("__init__.py")}


def test_every_package_folder_is_listed_in_pyproject():
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = _packages_under(REPO / "lerobot_index", "lerobot_index")
    found |= _packages_under(REPO / "converters", "lerobot_index.converters")
    assert found <= listed, f"add {sorted(found - listed)} to [tool.setuptools] packages"


def test_console_script_is_declared():
    eps = importlib.metadata.distribution(DIST).entry_points
    assert any(ep.name == "lerobot-index" and ep.value == "lerobot_index.cli:main" for ep in eps)


def test_the_rollout_recorder_does_not_import_the_evaluator():
    """`analysis/viz.py` records what `analysis/evaluate.py` rolls out; the reverse import (even inside a
    function) would make the two modules a circle again."""
    import ast

    import lerobot_index.analysis.viz as viz

    tree = ast.parse(Path(viz.__file__).read_text())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names}
    assert "lerobot_index.analysis.evaluate" not in imported
