"""A GwcNet-shaped network in the layout of the reference GwcNet checkout (`models.__models__`,
`models.gwcnet`): the fixture and benchmark stand-in for a user's own checkout."""
from models.gwcnet import GwcNet_G, GwcNet_GC, TinyGwcNet_GC

__models__ = {
    "gwcnet-g": GwcNet_G,
    "gwcnet-gc": GwcNet_GC,
    "tiny-gwcnet-gc": TinyGwcNet_GC,
}
