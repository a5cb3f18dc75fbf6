"""What a trained policy costs in the lab: its inference per tick, its process's start, and a
step across the process boundary, each beside a baseline timed in the same run.

    python bench/bench_policy.py [--model policy.onnx]

Without ``--model``, the policy is an MLP of SB3's default shape for Navigate-v0 (22 inputs,
two hidden layers of 64, tanh; random weights: the cost does not depend on them), written
to ONNX with ``onnx.helper`` (:mod:`tests.lab.onnx_models`). With one (``python -m
lab.examples.train_navigate`` writes ``policies/navigate.onnx``), that model.

- inference: ``OnnxPolicy.actions`` (onnxruntime) for 1 and 4 observations, beside the
  same MLP as three numpy matrix products;
- the whole tick in the policy's process: the observation built from the poses and the map
  (the rays cast), the model run, the commands made (``OnnxPolicy.step``, four robots);
- its process: a confined policy process started, onnxruntime imported, the model loaded
  and set up, beside a Python program's (the shipped example) and ``python -c pass``;
- a step through the process (JSON both ways), beside the Python example's.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(1, str(Path(__file__).parents[1]))  # the repository: the tests' model builder
from bench_lab import EXAMPLE, INFO, OBS  # noqa: E402
from common import median_seconds, report  # noqa: E402

from lab.contract import Info  # noqa: E402
from lab.policy import OnnxPolicy, PolicyManifest  # noqa: E402
from lab.process import ProgramProcess  # noqa: E402
from tests.lab.onnx_models import mlp  # noqa: E402


def sb3_shaped(path: Path, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """An MLP 22 -> 64 -> 64 -> 2 with tanh (SB3's MlpPolicy for Navigate-v0) in ``path``,
    its manifest beside it; returns its layers."""
    rng = np.random.default_rng(seed)
    sizes = [22, 64, 64, 2]
    layers = [
        (rng.normal(0, 0.3, (a, b)), rng.normal(0, 0.1, b)) for a, b in zip(sizes, sizes[1:], strict=False)
    ]
    mlp(path, layers, activation="Tanh")
    path.with_suffix(".toml").write_text(PolicyManifest("Navigate-v0").dumps())
    return layers


def numpy_mlp(layers: list[tuple[np.ndarray, np.ndarray]], x: np.ndarray) -> np.ndarray:
    for k, (w, b) in enumerate(layers):
        x = x @ w + b
        if k < len(layers) - 1:
            x = np.tanh(x)
    return x


def fresh(command: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, check=False, capture_output=True)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, help="an ONNX policy with its manifest beside it")
    args = parser.parse_args()
    scratch = Path(tempfile.mkdtemp(prefix="bench-policy-"))
    model = args.model or scratch / "navigate.onnx"
    layers = None if args.model else sb3_shaped(model)
    policy = OnnxPolicy.load(model)
    rng = np.random.default_rng(1)
    one, four = rng.uniform(-1, 1, (1, 22)).astype(np.float32), rng.uniform(-1, 1, (4, 22)).astype(np.float32)
    rows = [
        (
            "onnxruntime, 1 observation",
            f"{median_seconds(lambda: policy.actions(one), 2001, 50) * 1e6:.1f} us",
        ),
        (
            "onnxruntime, 4 observations",
            f"{median_seconds(lambda: policy.actions(four), 2001, 50) * 1e6:.1f} us",
        ),
    ]
    if layers is not None:
        bare = median_seconds(lambda: numpy_mlp(layers, four), 2001, 50)
        rows.append(("the same MLP in numpy, 4", f"{bare * 1e6:.1f} us"))
    info = Info.from_json(INFO)
    policy.setup(info)
    tick = median_seconds(lambda: policy.step(OBS), 2001, 50)
    rows += [
        ("the whole tick, 4 robots", f"{tick * 1e6:.0f} us (observation, rays, model, commands)"),
        ("share of a 33 ms control period", f"{100 * tick / (1 / 30):.2f} %"),
    ]
    report(f"inference of {model.name} (median of 2,001)", rows)

    def started(program: Path) -> float:
        def start_and_close() -> None:
            with ProgramProcess(program, scratch / "s", scratch / "out.txt") as process:
                process.setup(INFO)

        return median_seconds(start_and_close, repeats=5)

    policy_start, program_start = started(model), started(EXAMPLE)
    bare_start = median_seconds(lambda: fresh([sys.executable, "-c", "pass"]), repeats=5)
    report(
        "a confined process, started and set up (median of 5)",
        [
            ("the policy (onnxruntime, the map, the rays)", f"{policy_start * 1000:.0f} ms"),
            (
                "the shipped Python example",
                f"{program_start * 1000:.0f} ms ({policy_start / program_start:.1f}x)",
            ),
            ("bare python -c pass", f"{bare_start * 1000:.0f} ms ({policy_start / bare_start:.1f}x)"),
        ],
    )
    obs = OBS.as_json(obstacles=False)  # as the pilot sends a step: the obstacles went with the first
    steps = {}
    for name, program in (("policy", model), ("example", EXAMPLE)):
        with ProgramProcess(program, scratch / "s", scratch / "out.txt") as process:
            process.setup(INFO)
            process.step(OBS.as_json())
            steps[name] = median_seconds(lambda process=process: process.step(obs), repeats=2001, warmup=50)
    report(
        "one step through the process, four robots (median of 2,001)",
        [
            ("the policy", f"{steps['policy'] * 1e6:.0f} us"),
            (
                "the shipped Python example",
                f"{steps['example'] * 1e6:.0f} us ({steps['policy'] / steps['example']:.2f}x)",
            ),
        ],
    )


if __name__ == "__main__":
    main()
