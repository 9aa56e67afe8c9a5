"""The grasp manners hand synthesis can aim for: which hand regions must touch, which parts stay
off the object, how wide the object may be across the grasp, and the posture the hand starts in.

The starting posture (``base``, joint values by name) curls the fingers that take no part and
sets the working fingers half open; the synthesis then opens the thumb against the working pads
(:func:`harness.hands.synthesis.preshape`) before it meets the object.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import ConfigError
from .skeleton import PALM

_CURLED = {"mcp_flexion": 1.2, "pip_flexion": 1.5, "dip_flexion": 0.9}
_HALF = {"mcp_flexion": 0.45, "pip_flexion": 0.5, "dip_flexion": 0.35}


def _fingers(posture: dict[str, float], *fingers: str) -> dict[str, float]:
    return {f"{finger}_{joint}": value for finger in fingers for joint, value in posture.items()}


@dataclass(frozen=True)
class Manner:
    """A grasp manner.

    name : ``pinch``, ``tripod``, ``power`` or ``lateral``
    targets : hand regions (:meth:`harness.hands.labels.VertexLabels.region`) that must touch;
        the first is the thumb's, opposite the others (for ``power``: the palm's, the fingers
        wrapping round)
    clear_parts : parts (0..4 thumb..little, 5 palm) kept off the object
    width_m : (lowest, highest) thickness of the object across the grasp, m
    aperture_m : the gap the thumb's pad opens to against the other fingers' target pads before
        closing, m
    base : starting joint values by name (the others 0)
    """

    name: str
    targets: tuple[str, ...]
    clear_parts: tuple[int, ...]
    width_m: tuple[float, float]
    aperture_m: float
    base: dict[str, float] = field(default_factory=dict)

    @property
    def wraps(self) -> bool:
        return self.targets[0] == "palm"


MANNERS: dict[str, Manner] = {
    "pinch": Manner("pinch", ("thumb_pad", "index_pad"), (2, 3, 4, PALM), (0.005, 0.075), 0.09,
                    {**_fingers(_HALF, "index"), **_fingers(_CURLED, "middle", "ring", "little")}),
    "tripod": Manner("tripod", ("thumb_pad", "index_pad", "middle_pad"), (3, 4, PALM), (0.005, 0.075), 0.09,
                     {**_fingers(_HALF, "index", "middle"), **_fingers(_CURLED, "ring", "little")}),
    "power": Manner("power", ("palm", "thumb_pad", "index_pad", "middle_pad", "ring_pad", "little_pad"), (),
                    (0.006, 0.09), 0.08, _fingers({"mcp_flexion": 0.5, "pip_flexion": 0.6, "dip_flexion": 0.4},
                                                  "index", "middle", "ring", "little")),
    "lateral": Manner("lateral", ("thumb_pad", "index_side"), (2, 3, 4, PALM), (0.002, 0.03), 0.05,
                      {"index_mcp_flexion": 0.9, "index_pip_flexion": 1.3, "index_dip_flexion": 0.8,
                       **_fingers(_CURLED, "middle", "ring", "little")}),
}


def manner(name: str) -> Manner:
    if name not in MANNERS:
        raise ConfigError(f"unknown grasp manner {name!r}; manners: {', '.join(MANNERS)}")
    return MANNERS[name]
