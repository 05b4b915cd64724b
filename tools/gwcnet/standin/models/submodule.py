"""Building blocks and the two cost-volume builders, written the way training code writes them: into
zero-filled volumes in place (what `export_gwcnet` replaces at export time)."""
import torch
import torch.nn as nn


def conv2d_bn(cin, cout, kernel, stride, dilation=1):
    pad = dilation * (kernel // 2)
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, stride, pad, dilation=dilation, bias=False), nn.BatchNorm2d(cout)
    )


def conv3d_bn(cin, cout, kernel, stride):
    return nn.Sequential(nn.Conv3d(cin, cout, kernel, stride, kernel // 2, bias=False), nn.BatchNorm3d(cout))


class ResidualBlock(nn.Module):
    def __init__(self, cin, cout, stride, dilation):
        super().__init__()
        self.conv1 = nn.Sequential(conv2d_bn(cin, cout, 3, stride, dilation), nn.ReLU(inplace=True))
        self.conv2 = conv2d_bn(cout, cout, 3, 1, dilation)
        self.skip = None if stride == 1 and cin == cout else conv2d_bn(cin, cout, 1, stride)

    def forward(self, x):
        skip = x if self.skip is None else self.skip(x)
        return self.conv2(self.conv1(x)) + skip


def build_gwc_volume(left, right, maxdisp, groups):
    b, c, h, w = left.shape
    volume = left.new_zeros([b, groups, maxdisp, h, w])
    for d in range(maxdisp):
        l = left[:, :, :, d:]
        r = right[:, :, :, : w - d]
        volume[:, :, d, :, d:] = (l * r).view(b, groups, c // groups, h, w - d).mean(dim=2)
    return volume.contiguous()


def build_concat_volume(left, right, maxdisp):
    b, c, h, w = left.shape
    volume = left.new_zeros([b, 2 * c, maxdisp, h, w])
    for d in range(maxdisp):
        volume[:, :c, d, :, d:] = left[:, :, :, d:]
        volume[:, c:, d, :, d:] = right[:, :, :, : w - d]
    return volume.contiguous()


def disparity_regression(probabilities, maxdisp):
    values = torch.arange(0, maxdisp, dtype=probabilities.dtype, device=probabilities.device)
    return torch.sum(probabilities * values.view(1, maxdisp, 1, 1), 1)
