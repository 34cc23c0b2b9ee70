"""The ament_python package brush_cell: package.xml, the ament index marker, and the executables
`ros2 run brush_cell <exec>` finds, installed into a prefix and found through ament_index_python."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = ("twin", "vision", "robot_emulator", "llts_emulator", "recorder")


def test_package_xml_names_every_ros_dependency():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "brush_cell"
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert root.findtext("version") == project["version"]
    assert root.find("export/build_type").text == "ament_python"
    deps = {e.text for e in root.findall("exec_depend")}
    imported = set()
    for path in (ROOT / "brush_nodes").rglob("*.py"):
        imported |= set(re.findall(r"^\s*(?:from|import) (\w+_msgs|rclpy|rcl_interfaces|"
                                   r"builtin_interfaces|ament_index_python)\b",
                                   path.read_text(), flags=re.M))
    for path in (ROOT / "brush_msgs_py").rglob("*.py"):
        imported |= set(re.findall(r"^\s*(?:from|import) (\w+_msgs)\b", path.read_text(), flags=re.M))
    from brush_msgs_py.contract import TOPICS
    imported |= {t.type_name.split("/")[0] for t in TOPICS.values()}
    imported.discard("brush_msgs")
    missing = sorted(imported - deps)
    assert not missing, f"package.xml lacks exec_depend {missing}"
    from brush_nodes.launch_file import EXECUTABLES as LAUNCH_EXECS, PACKAGE
    assert PACKAGE == "brush_cell" and tuple(LAUNCH_EXECS) == EXECUTABLES
    assert (ROOT / "resource" / "brush_cell").is_file()
    for e in EXECUTABLES:
        assert os.access(ROOT / "ros2" / "lib" / e, os.X_OK), e


@pytest.mark.slow
def test_install_into_a_prefix_and_find_it_through_the_ament_index(tmp_path):
    prefix = tmp_path / "install"
    # --ignore-installed: without it pip uninstalls the venv's own (editable) brush-cell before installing
    # into the prefix, and every later test that starts a console script or a script file fails
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--ignore-installed",
                        "--prefix", str(prefix), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert subprocess.run([sys.executable, "-m", "pip", "show", "-q", "brush-cell"]).returncode == 0, \
        "the prefix install removed brush-cell from the test venv"
    assert r.returncode == 0, r.stderr[-3000:]
    site = next(prefix.glob("lib/python3*/site-packages"))
    env = {**os.environ, "AMENT_PREFIX_PATH": str(prefix), "PYTHONPATH": str(site)}
    probe = ("from ament_index_python.packages import get_package_prefix, get_package_share_directory,"
             " get_packages_with_prefixes\n"
             "print(get_package_prefix('brush_cell'))\n"
             "print(get_package_share_directory('brush_cell'))\n"
             "print('brush_cell' in get_packages_with_prefixes())\n")
    r = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got_prefix, share, listed = r.stdout.split()
    assert Path(got_prefix) == prefix and listed == "True"
    assert (Path(share) / "package.xml").is_file()
    assert sorted(p.name for p in (Path(share) / "launch").iterdir()) == [
        "twin_robot.launch.yaml", "vision_llts.launch.yaml"]
    # what `ros2 run brush_cell twin --help` executes: <prefix>/lib/brush_cell/twin
    for e in EXECUTABLES:
        exe = Path(got_prefix) / "lib" / "brush_cell" / e
        assert os.access(exe, os.X_OK), exe
    path = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"  # python3 = this one
    r = subprocess.run([str(prefix / "lib" / "brush_cell" / "twin"), "--help"], cwd=tmp_path,
                       env={**env, "PATH": path}, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: twin ") and "scene" in r.stdout
    assert str(site) in subprocess.run(
        [sys.executable, "-c", "import brush_nodes; print(brush_nodes.__file__)"], cwd=tmp_path,
        env=env, capture_output=True, text=True).stdout  # the installed copy ran, not the checkout
