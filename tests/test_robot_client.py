"""The C++ robot client (examples/robot_client): built with CMake against the libtorch
inside the torch wheel by docs/robot.md's commands as pasted, it answers a query from the
exported artifacts bit for bit as Python does, and prints the module's one-line refusal of
a bad input."""

from __future__ import annotations

import shutil
import subprocess
import warnings
from pathlib import Path

import pytest
import torch

from dcgait.robot import PRESETS

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("c++") is None,
                                reason="the C++ client needs cmake and a C++ compiler")


def _readme_commands() -> str:
    """docs/robot.md's C++ example, as a user pastes it."""
    text = (ROOT / "docs" / "robot.md").read_text()
    start = text.index("```bash\ndcgait export hydra.run.dir=build/export")
    return text[start + len("```bash\n"):text.index("```", start + 8)]


@pytest.fixture(scope="module")
def client(tmp_path_factory) -> tuple[Path, Path]:
    """The commands of docs/robot.md run as pasted (in a folder holding the examples): the built
    client and the folder with the shipped model's artifacts."""
    work = tmp_path_factory.mktemp("robot_client")
    shutil.copytree(ROOT / "examples" / "robot_client", work / "examples" / "robot_client")
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", _readme_commands()], cwd=work,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    printed = {line.split()[0] for line in done.stdout.splitlines() if line.strip()}
    assert {"log_likelihood", "params", "targets"} <= printed
    return work / "build" / "robot_client" / "robot_client", work / "build" / "export"


def run_client(client, lengths, height=0.02, behavior=0, *extra):
    binary, work = client
    return subprocess.run([str(binary), str(work / "robot_inference.pt"), str(work / "cpg.pt"),
                           repr(height), str(behavior), *(repr(float(v)) for v in lengths),
                           *extra], capture_output=True, text=True, timeout=120)


def test_cpp_client_matches_python_bit_for_bit(client):
    lengths = PRESETS["tall"].lengths().flatten().tolist()
    out = run_client(client, lengths, 0.02, 0, "--steps", "30")
    assert out.returncode == 0, out.stderr
    rows = {line.split()[0]: [float(v) for v in line.split()[1:]]
            for line in out.stdout.splitlines()}
    _, work = client
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as the client runs
    warnings.filterwarnings("ignore", r"`torch\.jit\.\w+` is deprecated", DeprecationWarning)
    try:
        module = torch.jit.load(str(work / "robot_inference.pt"))
        cpg = torch.jit.load(str(work / "cpg.pt"))
        with torch.no_grad():
            params, log_likelihood = module(torch.tensor(lengths, dtype=torch.float64)
                                            .reshape(1, 6, 3),
                                            torch.tensor([0.02], dtype=torch.float64),
                                            torch.tensor([0]))
            x, y = cpg.integrate(params[:, 0], 30, 1.0 / 120)
            targets = cpg.joint_targets(x, y)
    finally:
        torch.set_num_threads(threads)
    assert rows["log_likelihood"] == log_likelihood[0].tolist()
    assert rows["params"] == params[0, 0].tolist()
    assert rows["targets"][0] == 31 and rows["targets"][1:] == targets[0].flatten().tolist()


def test_cpp_client_prints_the_modules_one_line_refusal(client):
    lengths = PRESETS["normal"].lengths().flatten().tolist()
    lengths[5] = -0.1206  # leg LM, tibia
    out = run_client(client, lengths)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr == "error: lengths[0, 1, 2] (LM tibia) = -0.1206 is outside " \
                         "[0.005, 0.5] m\n"
    nan_height = run_client(client, PRESETS["normal"].lengths().flatten().tolist(),
                            float("nan"))
    assert nan_height.returncode == 2
    assert nan_height.stderr == "error: obstacle_height[0] = nan is outside [0.0, 0.1] m\n"


def test_cpp_client_bench_reports_latency(client):
    out = run_client(client, PRESETS["normal"].lengths().flatten().tolist(), 0.0, 0,
                     "--bench", "50")
    assert out.returncode == 0, out.stderr
    words = out.stdout.split()
    assert words[0] == "queries" and words[1] == "50" and float(words[3]) > 0
