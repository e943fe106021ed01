"""Belief tensors <-> std_msgs/Float64MultiArray with a filled-in MultiArrayLayout (row-major)."""

from __future__ import annotations

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout


def to_multiarray(tensor: np.ndarray, labels: tuple[str, ...]) -> Float64MultiArray:
    """``tensor`` (any rank) as a Float64MultiArray whose dims carry labels, sizes and strides."""
    tensor = np.ascontiguousarray(tensor, dtype=np.float64)
    if len(labels) != tensor.ndim:
        raise ValueError(f"{len(labels)} labels for a rank-{tensor.ndim} tensor")
    strides = np.cumprod([1, *tensor.shape[::-1]])[::-1][1:] if tensor.ndim else []
    dims = [MultiArrayDimension(label=label, size=int(size), stride=int(stride * size))
            for label, size, stride in zip(labels, tensor.shape, strides, strict=True)]
    msg = Float64MultiArray(layout=MultiArrayLayout(dim=dims, data_offset=0))
    msg.data = tensor.ravel()
    return msg


def from_multiarray(msg: Float64MultiArray) -> np.ndarray:
    """The tensor of a Float64MultiArray written by :func:`to_multiarray` (checks the layout)."""
    shape = tuple(int(d.size) for d in msg.layout.dim)
    data = np.asarray(msg.data, dtype=np.float64)[msg.layout.data_offset:]
    if int(np.prod(shape)) != data.size:
        raise ValueError(f"layout {shape} does not fit {data.size} values")
    expected = np.cumprod([1, *shape[::-1]])[::-1][:-1]
    if [int(d.stride) for d in msg.layout.dim] != [int(s) for s in expected]:
        raise ValueError("layout strides are not row-major")
    return data.reshape(shape)
