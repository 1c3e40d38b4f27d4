"""The paper's per-step algorithm: a torch Deep SVDD forward, then an L1 argmin over D."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn


class Reference:
    """Timed beside ioda in the same run, so the speed-up survives a noisy machine.

    The torch network carries the weights of the fitted ioda Deep SVDD, so both flag the
    same states (up to float32 rounding).
    """

    def __init__(self, det, D: np.ndarray):
        layers: list[nn.Module] = []
        for i, W in enumerate(det.weights_):
            lin = nn.Linear(W.shape[0], W.shape[1], bias=False)
            lin.weight.data = torch.as_tensor(W.T.copy(), dtype=torch.float32)
            layers.append(lin)
            if i < len(det.weights_) - 1:
                layers.append(nn.LeakyReLU(0.1))
        self.net = nn.Sequential(*layers).eval()
        self.center = torch.as_tensor(det.center_, dtype=torch.float32)
        self.mean, self.scale, self.threshold = det.mean_, det.scale_, det.threshold_
        self.D = D

    def score(self, s: np.ndarray) -> float:
        x = torch.as_tensor((s - self.mean) / self.scale, dtype=torch.float32).reshape(1, -1)
        with torch.no_grad():
            return float(((self.net(x) - self.center) ** 2).sum())

    def step(self, s: np.ndarray) -> np.ndarray:
        if self.score(s) > self.threshold:
            return self.D[np.abs(self.D - s).sum(1).argmin()]
        return s

    def project(self, s: np.ndarray) -> np.ndarray:
        """The OOD branch, taken unconditionally (the forward pass, then the argmin)."""
        self.score(s)
        return self.D[np.abs(self.D - s).sum(1).argmin()]
