"""Latency of one online query (context to 8 beams) with the paper's 2,280,960-weight model.

Measures, on one thread, the median latency of a single query and the batched throughput of

- the eager :class:`~dcgait.robot_inference.RobotInference` (encoder, folded scorer, exact beam
  search), with and without :func:`~dcgait.export.query_beams`' input checks;
- the exported TorchScript module (``robot_inference.pt``, loaded back);
- the ``torch.export`` scoring program followed by the scripted beam search;
- a naive query, as h2sl does it: every weight of ``W[2, 180, 48, 132]`` summed against the
  context and the value-feature table per query (no folded table), then a sequential
  48-step beam search;

and prints them against the paper's 0.075 s per query (Sec. V); then the single query's
median and p99 from Python (TorchScript, under ``torch.inference_mode`` as the robot should
run it, and under ``torch.no_grad``; in this process and in a robot-like one that loads only
torch and the module) and from the C++ client (``examples/robot_client``, when built, under
``c10::InferenceMode``) with one thread, and torch's default threads beside
one thread while every core is kept busy by other processes (a robot's controller shares its
cores). Beside the factor graph's module, in the same run and on the same context, the
single query's median and p99 of the gait-mode model's exported module
(:class:`~dcgait.robot_inference.ModesInference`, in this process and in the robot-like one):
a ``--modes`` file, else gait modes fitted here on the shipped library with the model's
features (:class:`~dcgait.gait_modes.ModesConfig` defaults). Timings are under inference mode
unless said otherwise::

    python scripts/bench_inference.py                 # dcgait/data/model.pt, else random weights
    python scripts/bench_inference.py --checkpoint outputs/.../model.pt
    python scripts/bench_inference.py --cpp build/robot_client/robot_client
    python scripts/bench_inference.py --modes outputs/.../modes.pt
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch
import yaml
from bench_beam import median_seconds, sequential_beam_search

from dcgait.export import export_program, export_torchscript, query_beams
from dcgait.factor_graph import FactorGraph, load_checkpoint, save_checkpoint
from dcgait.features import FeatureSpec
from dcgait.gait_modes import GaitModes, fit_modes, load_modes, save_modes
from dcgait.library import BehaviorLibrary
from dcgait.robot import PRESETS
from dcgait.robot_inference import RobotInference
from dcgait.search import BeamSearch

REPO = Path(__file__).resolve().parent.parent
PAPER_SECONDS = 0.075


def paper_model(checkpoint: Path, seed: int) -> tuple[FactorGraph, str]:
    """The shipped (or given) checkpoint if it exists, else random weights of the paper spec."""
    paper = REPO / "dcgait/conf/features/paper.yaml"
    spec = FeatureSpec.from_dict(yaml.safe_load(paper.read_text()))
    if checkpoint.is_file():
        model, _ = load_checkpoint(checkpoint, spec)
        return model, f"trained weights from {checkpoint}"
    model = FactorGraph(spec)
    with torch.no_grad():
        # Std 0.05 keeps the logits of order 1, like a trained model's (a level sums ~500 weights).
        model.W.normal_(std=0.05, generator=torch.Generator().manual_seed(seed))
    return model, f"random weights (no checkpoint at {checkpoint})"


def modes_model(path: Path | None, spec: FeatureSpec) -> tuple[GaitModes, str]:
    """The ``--modes`` file if given, else gait modes fitted on the shipped library."""
    if path is not None:
        model, _ = load_modes(path)
        if model.spec != spec:
            raise SystemExit(f"error: gait modes {path} have features {model.spec}, the "
                             f"factor graph {spec}")
        return model, f"gait modes from {path}"
    return fit_modes(BehaviorLibrary.load(), spec), "gait modes fitted on the shipped library"


def latencies(call, repeats: int, warmup: int = 100) -> np.ndarray:
    """Wall times of ``repeats`` calls after ``warmup``, seconds."""
    for _ in range(warmup):
        call()
    times = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        call()
        times[i] = time.perf_counter() - start
    return times


def aten_calls(call, repeats: int = 10) -> int:
    """ATen operator calls of one ``call()`` (nested ones included), by the profiler."""
    with torch.autograd.profiler.profile() as prof:
        for _ in range(repeats):
            call()
    return sum(event.count for event in prof.key_averages()) // repeats


def _spin(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def cpp_latency(binary: Path, inference: Path, cpg: Path, lengths, repeats: int) -> tuple:
    """The C++ client's median and p99 of one query, ms (its ``--bench``)."""
    out = subprocess.run([str(binary), str(inference), str(cpg), "0.02", "0",
                          *(repr(float(v)) for v in lengths), "--bench", str(repeats)],
                         capture_output=True, text=True, timeout=600, check=True)
    words = out.stdout.split()
    return float(words[3]), float(words[5])


#: A robot's Python process: torch and the exported module, nothing else (dcgait not
#: imported, no eager model in memory, whose heap slows every small op a few per cent).
PYTHON_CLIENT = """
import sys, time, warnings
import numpy as np, torch
warnings.simplefilter("ignore", DeprecationWarning)  # TorchScript is the robot's format
torch.set_num_threads(1)
module = torch.jit.load(sys.argv[1])
query = (torch.tensor([float(v) for v in sys.argv[3:]], dtype=torch.float64).view(1, 6, 3),
         torch.tensor([0.02], dtype=torch.float64), torch.zeros(1, dtype=torch.long))
for mode in (torch.inference_mode, torch.no_grad):
    with mode():
        for _ in range(500):
            module(*query)
        times = np.empty(int(sys.argv[2]))
        for i in range(len(times)):
            start = time.perf_counter()
            module(*query)
            times[i] = time.perf_counter() - start
    print(np.median(times) * 1e3, np.percentile(times, 99) * 1e3)
"""


def python_client_latency(inference: Path, lengths, repeats: int) -> list[tuple[float, float]]:
    """Median and p99 of one query, ms, from :data:`PYTHON_CLIENT` in a fresh process:
    under inference mode, then under ``no_grad``."""
    out = subprocess.run([sys.executable, "-c", PYTHON_CLIENT, str(inference), str(repeats),
                          *(repr(float(v)) for v in lengths)],
                         capture_output=True, text=True, timeout=600, check=True)
    return [tuple(map(float, line.split())) for line in out.stdout.splitlines()]


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=REPO / "dcgait/data/model.pt")
    parser.add_argument("--width", type=int, default=8, help="beam width")
    parser.add_argument("--batch", type=int, default=256, help="B for the throughput figure")
    parser.add_argument("--repeats", type=int, default=1000, help="timed single queries")
    parser.add_argument("--naive-repeats", type=int, default=50, help="timed naive queries")
    parser.add_argument("--batch-repeats", type=int, default=20, help="timed batched queries")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cpp", type=Path, default=REPO / "build/robot_client/robot_client",
                        help="the built C++ client (skipped when absent)")
    parser.add_argument("--modes", type=Path, default=None,
                        help="a gait-modes file (dcgait.gait_modes.save_modes); default: fit "
                             "one on the shipped library")
    return parser.parse_args()


def export_and_run_clients(model, modes, width: int, args) -> tuple:
    """Both models exported and loaded back (the factor graph's TorchScript module and
    ``torch.export`` program, the gait modes' module, a beam search scripted), and the
    robot-like Python client's and the C++ client's latencies measured on them."""
    spec = model.spec
    with tempfile.TemporaryDirectory() as tmp:
        checkpoint = save_checkpoint(Path(tmp) / "model.pt", model, {})
        inference_path, _ = export_torchscript(checkpoint, Path(tmp) / "robot_inference.pt",
                                               spec, width)
        program_path = export_program(checkpoint, Path(tmp) / "scoring_program.pt2", spec)
        with warnings.catch_warnings():
            # TorchScript is deprecated since torch 2.9 but is the robot's artifact format.
            warnings.simplefilter("ignore", DeprecationWarning)
            scripted = torch.jit.load(str(inference_path))
            scripted_search = torch.jit.script(BeamSearch(width))
        modes_path, _ = export_torchscript(save_modes(Path(tmp) / "modes.pt", modes, {}),
                                           Path(tmp) / "modes" / "robot_inference.pt", spec,
                                           width)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            scripted_modes = torch.jit.load(str(modes_path))
        program = torch.export.load(str(program_path)).module()
        normal = PRESETS["normal"].lengths().flatten().tolist()
        client = python_client_latency(inference_path, normal, args.repeats * 5)
        modes_client = python_client_latency(modes_path, normal, args.repeats * 5)
        cpp = (cpp_latency(args.cpp, inference_path, inference_path.parent / "cpg.pt", normal,
                           args.repeats * 5) if args.cpp.is_file() else None)
    return scripted, scripted_search, scripted_modes, program, client, modes_client, cpp


def main() -> None:
    args = parse_args()

    default_threads = torch.get_num_threads()
    torch.set_num_threads(args.threads)
    model, source = paper_model(args.checkpoint, args.seed)
    model.requires_grad_(False)
    spec, width = model.spec, args.width
    module = RobotInference(model, width)
    modes, modes_source = modes_model(args.modes, spec)
    scripted, scripted_search, scripted_modes, program, client, modes_client, cpp = \
        export_and_run_clients(model, modes, width, args)

    robot, height = PRESETS["normal"], 0.02
    query = (robot.lengths().unsqueeze(0), torch.tensor([height], dtype=torch.float64),
             torch.zeros(1, dtype=torch.long))
    lengths = torch.stack([PRESETS[n].lengths() for n in PRESETS]).repeat(
        args.batch // len(PRESETS) + 1, 1, 1)[: args.batch]
    batch = (lengths, torch.linspace(0.0, 0.05, args.batch, dtype=torch.float64),
             torch.zeros(args.batch, dtype=torch.long))

    def naive():
        context = spec.context_features(robot, height, "walk", dtype=model.W.dtype)
        # FactorGraph.log_p_true of one context contracts all of W with it (2 V P C products)
        # and then with the value features: the unfolded model, as h2sl scores it.
        return sequential_beam_search(model.log_p_true(context.unsqueeze(0))[0], width)

    # The compared implementations must find the same beams, or the comparison means nothing.
    with torch.no_grad():
        _, expected = module(*query)
        torch.testing.assert_close(scripted(*query)[1], expected, rtol=0, atol=1e-6)
        torch.testing.assert_close(naive()[1].double(), expected[0], rtol=0, atol=1e-3)
        _, modes_params, modes_ll = modes.beams(robot, height, "walk", width)
        modes_beams = scripted_modes(*query)
        assert torch.equal(modes_beams[0][0], modes_params)
        torch.testing.assert_close(modes_beams[1][0], modes_ll, rtol=0, atol=1e-12)

    singles = {
        "query_beams() eager, with input checks": lambda: query_beams(module, robot, height,
                                                                      width=width),
        "RobotInference eager": lambda: module(*query),
        "robot_inference.pt TorchScript": lambda: scripted(*query),
        "scoring_program.pt2 + BeamSearch TorchScript": lambda: scripted_search(
            program(*query)),
    }
    with torch.inference_mode():
        seconds = {name: median_seconds(call, args.repeats, warmup=100)
                   for name, call in singles.items()}
        naive_name = f"naive: all of W per query + {spec.counts[2]}-step beam"
        seconds[naive_name] = median_seconds(naive, args.naive_repeats, warmup=5)
        batched = {name: median_seconds(call, args.batch_repeats, warmup=3) for name, call in {
            "RobotInference eager": lambda: module(*batch),
            "robot_inference.pt TorchScript": lambda: scripted(*batch),
        }.items()}
        if default_threads != args.threads:
            # A batch is offline work, free to use every core; the robot's query is not.
            torch.set_num_threads(default_threads)
            batched[f"robot_inference.pt TorchScript, {default_threads} threads"] = \
                median_seconds(lambda: scripted(*batch), args.batch_repeats, warmup=3)
            torch.set_num_threads(args.threads)

    print_medians(f"{spec} ({source}); beam width {width}", args, seconds, naive_name, batched)
    print_tails(args, scripted, scripted_modes, query, client, modes_client, cpp,
                f"{modes_source}, {len(modes.ids)} modes")
    print_under_load(scripted, query, args.repeats, args.threads, default_threads)


def print_medians(what: str, args, seconds: dict, naive_name: str, batched: dict) -> None:
    """The single query's medians against the paper's and the naive query's, then the
    batched throughput."""
    load = ", ".join(f"{value:.1f}" for value in os.getloadavg())
    print(f"{what}; {args.threads} thread(s), "
          f"torch {torch.__version__}, {os.cpu_count()} CPUs, load average {load}")
    print(f"{'one query (normal robot, 0.02 m), median':50s} {'ms':>9s} {'paper / this':>13s} "
          f"{'naive / this':>13s}")
    print(f"  {'paper (Sec. V, beam width 8)':48s} {PAPER_SECONDS * 1e3:9.3f} {1.0:12.1f}x "
          f"{seconds[naive_name] / PAPER_SECONDS:12.2f}x")
    for name, value in seconds.items():
        print(f"  {name:48s} {value * 1e3:9.3f} {PAPER_SECONDS / value:12.1f}x "
              f"{seconds[naive_name] / value:12.1f}x")
    print(f"batched B={args.batch}, median per batch")
    for name, value in batched.items():
        print(f"  {name:48s} {value * 1e3:9.2f} ms = {value / args.batch * 1e6:.1f} us/query, "
              f"{args.batch / value:,.0f} queries/s")


def print_tails(args, scripted, scripted_modes, query, client, modes_client, cpp,
                modes_source: str) -> None:
    """One query by stage, then the median and p99 of both models' modules: in this process,
    in a robot-like one and from the C++ client."""
    with torch.inference_mode():
        table = scripted.scoring(*query)
        stages = {"input checks": lambda: scripted.check_inputs(*query),
                  "context to log p (LookupScorer)": lambda: scripted.scoring(*query),
                  "exact beam search": lambda: scripted.search(table)}
        print("one query, robot_inference.pt, by stage: median us, ATen calls")
        for name, call in stages.items():
            print(f"  {name:48s} {median_seconds(call, args.repeats, warmup=100) * 1e6:9.1f} "
                  f"{aten_calls(call):9d}")
    print(f"one query, robot_inference.pt, {args.repeats * 5} calls: median and p99, ms")
    for mode in (torch.inference_mode, torch.no_grad):
        with mode():
            quiet = latencies(lambda: scripted(*query), args.repeats * 5)
        print(f"  {'Python, this process, ' + mode.__name__:48s} "
              f"{np.median(quiet) * 1e3:9.3f} {np.percentile(quiet, 99) * 1e3:9.3f}")
        if mode is torch.inference_mode:
            with mode():
                quiet_modes = latencies(lambda: scripted_modes(*query), args.repeats * 5)
    for mode, (median, p99) in zip(("inference_mode", "no_grad"), client, strict=True):
        print(f"  {'Python client process, 1 thread, ' + mode:48s} {median:9.3f} {p99:9.3f}")
    if cpp:
        print(f"  {'C++ client, 1 thread, InferenceMode':48s} {cpp[0]:9.3f} {cpp[1]:9.3f}")
    else:
        print(f"  C++ client: not built ({args.cpp}); see examples/robot_client/CMakeLists.txt")
    print(f"one query, the gait-mode model's robot_inference.pt ({modes_source}), "
          f"{args.repeats * 5} calls: median and p99, ms")
    print(f"  {'Python, this process, inference_mode':48s} {np.median(quiet_modes) * 1e3:9.3f} "
          f"{np.percentile(quiet_modes, 99) * 1e3:9.3f}")
    for mode, (median, p99) in zip(("inference_mode", "no_grad"), modes_client, strict=True):
        print(f"  {'Python client process, 1 thread, ' + mode:48s} {median:9.3f} {p99:9.3f}")


def print_under_load(scripted, query, repeats: int, threads: int, default_threads: int) -> None:
    """The module's median and p99 while every core is kept busy by other processes."""
    busy = [multiprocessing.Process(target=_spin, args=(3600.0,), daemon=True)
            for _ in range(os.cpu_count() or 1)]
    for p in busy:
        p.start()
    try:
        loaded = {}
        for used in dict.fromkeys((1, default_threads)):
            torch.set_num_threads(used)
            with torch.inference_mode():
                loaded[used] = latencies(lambda: scripted(*query), repeats, warmup=20)
    finally:
        for p in busy:
            p.terminate()
        torch.set_num_threads(threads)
    print(f"under load ({len(busy)} busy processes, one per CPU), Python: median and p99, ms")
    for used, times in loaded.items():
        label = f"{used} thread(s)" + (" (torch's default)" if used == default_threads
                                          else "")
        print(f"  {label:48s} {np.median(times) * 1e3:9.3f} {np.percentile(times, 99) * 1e3:9.3f}")


if __name__ == "__main__":
    main()
