"""Small ONNX policies built from numpy weights (onnx.helper), for the lab's policy tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def mlp(
    path: Path,
    layers: list[tuple[np.ndarray, np.ndarray]],
    *,
    inputs: int | None = None,
    activation: str = "Relu",
) -> Path:
    """An MLP ``obs -> (Gemm, activation)* -> Gemm`` of (weight (in, out), bias (out,))
    layers, written to ``path``; its input takes ``inputs`` numbers per row (the first
    layer's). ``activation``: an ONNX operator ("Relu", "Tanh")."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    width = inputs if inputs is not None else layers[0][0].shape[0]
    nodes, initializers, last = [], [], "obs"
    for k, (weight, bias) in enumerate(layers):
        initializers += [
            numpy_helper.from_array(weight.astype(np.float32), f"w{k}"),
            numpy_helper.from_array(bias.astype(np.float32), f"b{k}"),
        ]
        nodes.append(helper.make_node("Gemm", [last, f"w{k}", f"b{k}"], [f"z{k}"]))
        last = f"z{k}"
        if k < len(layers) - 1:
            nodes.append(helper.make_node(activation, [last], [f"h{k}"]))
            last = f"h{k}"
    nodes.append(helper.make_node("Identity", [last], ["action"]))
    graph = helper.make_graph(
        nodes,
        "policy",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", width])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["batch", layers[-1][0].shape[1]])],
        initializers,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


def steer_to_goal(path: Path, n_rays: int = 16, speed: float = 0.4) -> Path:
    """A policy of two layers that drives at ``speed`` of the top speed times the cosine of
    the goal's bearing (never backwards) and turns at the top rate times its sine."""
    width = 6 + n_rays
    first = np.zeros((width, 3))
    first[2, 0] = speed  # cos(bearing)
    first[1, 1], first[1, 2] = 1.0, -1.0  # sin(bearing), both signs through the ReLU
    second = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    return mlp(path, [(first, np.zeros(3)), (second, np.zeros(2))])
