"""The removal-cost network of the paper's appendix C (Fig. 3).

Input ``(N, 3, 40, 40)`` float masks (static map, box, stock pose; :mod:`.masks`), then:

=========  ==================================================================
Conv2d(1)  kernel 3, stride 2, pad 1, 16 channels, BatchNorm2d, ReLU, max-pool 2
Conv2d(2)  kernel 3, stride 2, pad 1, 32 channels, BatchNorm2d, ReLU, max-pool 2
Conv2d(3)  kernel 3, stride 1, pad 1, 32 channels, BatchNorm2d, ReLU, max-pool 2
FC(1)      flattened -> 128, ReLU
FC(2)      128 -> 64, ReLU
FC(3)      64 -> 1: the predicted removal time (normalised)
=========  ==================================================================

Two readings of the table, stated:

* The pools round up (``ceil_mode=True``): 40 -> 20 -> 10 -> 5 -> 3 -> 3 -> 2, so the
  flattened size is 32 x 2 x 2 = 128, the appendix's FC(1) input. Flooring pools would
  give 32 x 1 x 1. The size is computed from a dummy input, never hard-coded.
* The appendix's last row reads "in 64, out 128, ReLU"; what is predicted is one time
  in seconds, so FC(3) has one output and no ReLU (the target is standardised and may be
  negative; the estimator maps it back to seconds).
"""

from __future__ import annotations

import torch
from torch import nn

#: Conv layers of appendix C: (kernel, stride, padding, out channels).
CONV_LAYERS: tuple[tuple[int, int, int, int], ...] = ((3, 2, 1, 16), (3, 2, 1, 32), (3, 1, 1, 32))
#: Hidden widths of the fully connected layers of appendix C.
FC_LAYERS: tuple[int, ...] = (128, 64)


class CostNet(nn.Module):
    """Appendix C's CNN: three masks -> one (normalised) removal time.

    Args:
        mask_px: Side of the input masks [px] (40 in the paper).
        in_channels: Number of masks (3).
    """

    def __init__(self, mask_px: int = 40, in_channels: int = 3) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        channels = in_channels
        for kernel, stride, pad, out in CONV_LAYERS:
            layers += [
                nn.Conv2d(channels, out, kernel, stride=stride, padding=pad),
                nn.BatchNorm2d(out),
                nn.ReLU(),
                nn.MaxPool2d(2, ceil_mode=True),
            ]
            channels = out
        self.features = nn.Sequential(*layers)
        self.mask_px = mask_px
        with torch.no_grad():
            probe = torch.zeros(2, in_channels, mask_px, mask_px)  # 2: BatchNorm trains
            self.flat_dim = int(self.features(probe)[0].numel())
        fc: list[nn.Module] = []
        width = self.flat_dim
        for hidden in FC_LAYERS:
            fc += [nn.Linear(width, hidden), nn.ReLU()]
            width = hidden
        fc.append(nn.Linear(width, 1))
        self.head = nn.Sequential(*fc)

    def forward(self, masks: torch.Tensor) -> torch.Tensor:
        """``(N, 3, px, px)`` float masks -> ``(N,)`` normalised times."""
        return self.head(torch.flatten(self.features(masks), 1)).squeeze(1)
