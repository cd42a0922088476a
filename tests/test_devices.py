"""Training devices: every tensor training makes is on the chosen device, and the choice is checked.

This machine has no GPU, so the CUDA path itself cannot run here.  What can be
checked is what breaks it: a tensor created without ``device=`` lands on the
CPU and fails on a GPU with "Expected all tensors to be on the same device".
A torch function mode sees every factory call that our training code makes
and fails the test on one that does not name its device.
"""

from __future__ import annotations

import ast
import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.overrides import TorchFunctionMode

from hrc_viz.config import default_config
from hrc_viz.data.format import from_trajectories
from hrc_viz.intent import checkpoint
from hrc_viz.intent.report import task_gpus
from hrc_viz.intent.training import resolve_device, train

ROOT = Path(__file__).resolve().parents[1]
FACTORIES = {
    torch.tensor,
    torch.as_tensor,
    torch.zeros,
    torch.ones,
    torch.full,
    torch.empty,
    torch.arange,
    torch.linspace,
    torch.randn,
    torch.rand,
}
SMALL = dict(
    conv_channels=(8, 16), d_model=16, tf_head_dim=16, tf_ff=16, pf_d_model=16, pf_ff=16, pf_mlp=16
)


class DevicelessFactories(TorchFunctionMode):
    """Records factory calls from ``hrc_viz`` that do not say ``device=``."""

    def __init__(self):
        super().__init__()
        self.found: list[str] = []

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func in FACTORIES and "device" not in kwargs:
            caller = sys._getframe(1)
            if "hrc_viz" in Path(caller.f_code.co_filename).parts:
                self.found.append(
                    f"{func.__name__} at {Path(caller.f_code.co_filename).name}:{caller.f_lineno}"
                )
        return func(*args, **kwargs)


def tiny_dataset():
    rng = np.random.default_rng(3)
    trajs, labels = [], []
    for j in range(12):
        k = j % 2
        t = np.linspace(0, 1, 10 + j % 4)[:, None]
        trajs.append(t * np.array([1.0, 2.0 * k - 1.0, 0.0]) + rng.normal(0, 0.01, (len(t), 3)))
        labels.append(k)
    return from_trajectories(trajs, labels, ["l", "r"], 10.0)


def train_tiny(tmp_path, arch: str, device: str, name: str = "m.pt", **modes) -> dict:
    """One epoch of ``arch``; ``modes`` sets intent.prep_mode / intent.tf_attention."""
    return train(
        tiny_dataset(),
        None,
        arch,
        dataclasses.replace(default_config().intent, **modes),
        str(tmp_path / name),
        epochs=1,
        patience=1,
        progress=False,
        model_overrides=SMALL,
        device=device,
    )


@pytest.mark.parametrize(
    "arch,extra",
    [
        ("lstm", {}),  # centred: shared states plus recomputed windows
        ("lstm", {"prep_mode": "causal"}),  # one pass
        ("transformer", {}),  # per-prefix front end
        ("transformer", {"prep_mode": "causal", "tf_attention": "causal"}),  # forward_all
        ("pf", {}),
    ],
)
def test_training_names_the_device_of_every_tensor_it_makes(tmp_path, arch, extra):
    mode = DevicelessFactories()
    with mode:
        train_tiny(tmp_path, arch, "cpu", **extra)
    assert mode.found == [], f"{arch} {extra}: tensors made without device=: {mode.found}"


def test_the_factory_check_can_fail():
    """A deliberately deviceless factory call from a file under hrc_viz/ is caught."""
    mode = DevicelessFactories()
    code = compile("torch.zeros(2)", str(ROOT / "hrc_viz" / "planted.py"), "exec")
    with mode:
        exec(code, {"torch": torch})
    assert mode.found == ["zeros at planted.py:1"]


def test_training_code_does_not_use_from_numpy():
    """``torch.from_numpy`` always makes a CPU tensor and takes no device: training must not use it."""
    for name in ("training.py", "prefixes.py", "models.py"):
        tree = ast.parse((ROOT / "hrc_viz" / "intent" / name).read_text())
        calls = [
            n.lineno
            for n in ast.walk(tree)
            if isinstance(n, ast.Attribute) and n.attr == "from_numpy"
        ]
        assert calls == [], f"{name}: torch.from_numpy at lines {calls}"


def test_auto_is_cpu_without_a_gpu_and_gives_the_cpu_result(tmp_path):
    if torch.cuda.is_available():
        assert resolve_device("auto").type == "cuda"
        return
    assert resolve_device("auto") == torch.device("cpu")
    a = train_tiny(tmp_path, "lstm-noprep", "auto", "a.pt")
    c = train_tiny(tmp_path, "lstm-noprep", "cpu", "c.pt")
    assert a["device"].startswith("cpu") and a["log"] == [
        {**e, "seconds": a["log"][i]["seconds"]} for i, e in enumerate(c["log"])
    ]


def test_cuda_trains_like_cpu_or_says_there_is_no_gpu(tmp_path):
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="sees no CUDA GPU.*install the CUDA build"):
            train_tiny(tmp_path, "lstm", "cuda")
        return
    g = train_tiny(tmp_path, "lstm", "cuda", "g.pt")
    c = train_tiny(tmp_path, "lstm", "cpu", "c.pt")
    assert g["device"].startswith("cuda")
    assert g["log"][0]["train_loss"] == pytest.approx(c["log"][0]["train_loss"], rel=1e-3)
    model, _ = checkpoint.load(tmp_path / "g.pt")  # a GPU-trained checkpoint loads on the CPU
    assert next(model.parameters()).device.type == "cpu"


def test_unknown_device_is_refused():
    with pytest.raises(ValueError, match="unknown device 'tpu'"):
        resolve_device("tpu")


def test_ray_tasks_ask_a_gpu_only_for_cuda():
    icfg = default_config().intent
    assert task_gpus(icfg) == 0.0
    cuda = dataclasses.replace(icfg.train, device="cuda")
    assert task_gpus(dataclasses.replace(icfg, train=cuda)) == 1.0
