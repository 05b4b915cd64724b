"""Group-wise correlation stereo (Guo et al., CVPR 2019) at two widths: the paper's GwcNet-g/-gc and a
tiny one for test fixtures. Features at 1/4 size, gwc (+ concat) volume, stacked 3-D hourglasses."""
import torch
import torch.nn as nn
import torch.nn.functional as F

from models.submodule import (
    ResidualBlock,
    build_concat_volume,
    build_gwc_volume,
    conv2d_bn,
    conv3d_bn,
    disparity_regression,
)

FULL = dict(stem=32, layers=[(32, 3, 1, 1), (64, 16, 2, 1), (128, 3, 1, 1), (128, 3, 1, 2)],
            groups=40, concat=12, volume=32, hourglasses=3)
TINY = dict(stem=16, layers=[(16, 1, 1, 1), (32, 2, 2, 1), (32, 1, 1, 1), (32, 1, 1, 2)],
            groups=8, concat=4, volume=8, hourglasses=2)


class Features(nn.Module):
    """Stride-4 features: the last three stages concatenated (gwc) and a projection of them (concat)."""

    def __init__(self, size, concat):
        super().__init__()
        s = size["stem"]
        self.stem = nn.Sequential(
            conv2d_bn(3, s, 3, 2), nn.ReLU(inplace=True),
            conv2d_bn(s, s, 3, 1), nn.ReLU(inplace=True),
            conv2d_bn(s, s, 3, 1), nn.ReLU(inplace=True),
        )
        stages, cin = [], s
        for cout, blocks, stride, dilation in size["layers"]:
            stage = [ResidualBlock(cin, cout, stride, dilation)]
            stage += [ResidualBlock(cout, cout, 1, dilation) for _ in range(blocks - 1)]
            stages.append(nn.Sequential(*stage))
            cin = cout
        self.stages = nn.ModuleList(stages)
        self.channels = sum(c for c, *_ in size["layers"][1:])
        self.project = None
        if concat:
            self.project = nn.Sequential(
                conv2d_bn(self.channels, 128 if size is FULL else 32, 3, 1), nn.ReLU(inplace=True),
                nn.Conv2d(128 if size is FULL else 32, concat, 1, bias=False),
            )

    def forward(self, x):
        x = self.stages[0](self.stem(x))
        outputs = []
        for stage in self.stages[1:]:
            x = stage(x)
            outputs.append(x)
        gwc = torch.cat(outputs, 1)
        return gwc, (self.project(gwc) if self.project is not None else None)


class Hourglass(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.down1 = nn.Sequential(conv3d_bn(c, 2 * c, 3, 2), nn.ReLU(inplace=True),
                                   conv3d_bn(2 * c, 2 * c, 3, 1), nn.ReLU(inplace=True))
        self.down2 = nn.Sequential(conv3d_bn(2 * c, 4 * c, 3, 2), nn.ReLU(inplace=True),
                                   conv3d_bn(4 * c, 4 * c, 3, 1), nn.ReLU(inplace=True))
        self.up2 = nn.Sequential(nn.ConvTranspose3d(4 * c, 2 * c, 3, 2, 1, output_padding=1, bias=False),
                                 nn.BatchNorm3d(2 * c))
        self.up1 = nn.Sequential(nn.ConvTranspose3d(2 * c, c, 3, 2, 1, output_padding=1, bias=False),
                                 nn.BatchNorm3d(c))
        self.skip2 = conv3d_bn(2 * c, 2 * c, 1, 1)
        self.skip1 = conv3d_bn(c, c, 1, 1)

    def forward(self, x):
        d1 = self.down1(x)
        d2 = self.down2(d1)
        u2 = F.relu(self.up2(d2) + self.skip2(d1))
        return F.relu(self.up1(u2) + self.skip1(x))


class GwcNet(nn.Module):
    def __init__(self, maxdisp, use_concat_volume, size=FULL):
        super().__init__()
        self.maxdisp = maxdisp
        self.groups = size["groups"]
        self.concat = size["concat"] if use_concat_volume else 0
        self.features = Features(size, self.concat)
        c = size["volume"]
        self.entry = nn.Sequential(
            conv3d_bn(self.groups + 2 * self.concat, c, 3, 1), nn.ReLU(inplace=True),
            conv3d_bn(c, c, 3, 1), nn.ReLU(inplace=True),
        )
        self.hourglasses = nn.ModuleList([Hourglass(c) for _ in range(size["hourglasses"])])
        self.heads = nn.ModuleList([
            nn.Sequential(conv3d_bn(c, c, 3, 1), nn.ReLU(inplace=True), nn.Conv3d(c, 1, 3, 1, 1, bias=False))
            for _ in range(size["hourglasses"])
        ])

    def regress(self, head, cost, left):
        cost = F.interpolate(head(cost), [self.maxdisp, left.size()[2], left.size()[3]], mode="trilinear")
        return disparity_regression(F.softmax(torch.squeeze(cost, 1), dim=1), self.maxdisp)

    def forward(self, left, right):
        gwc_l, concat_l = self.features(left)
        gwc_r, concat_r = self.features(right)
        volume = build_gwc_volume(gwc_l, gwc_r, self.maxdisp // 4, self.groups)
        if self.concat:
            volume = torch.cat((volume, build_concat_volume(concat_l, concat_r, self.maxdisp // 4)), 1)
        cost = self.entry(volume)
        outputs = []
        for hourglass in self.hourglasses:
            cost = hourglass(cost)
            outputs.append(cost)
        if self.training:
            return [self.regress(head, out, left) for head, out in zip(self.heads, outputs)]
        return [self.regress(self.heads[-1], outputs[-1], left)]


def GwcNet_G(maxdisp):
    return GwcNet(maxdisp, use_concat_volume=False)


def GwcNet_GC(maxdisp):
    return GwcNet(maxdisp, use_concat_volume=True)


def TinyGwcNet_GC(maxdisp):
    return GwcNet(maxdisp, use_concat_volume=True, size=TINY)
