"""The held object: one description of its shape that every stage asks (see :mod:`.shapes`)."""

from proxexp.objects.shapes import (
    ALIGNED,
    BeamCaster,
    BeamFans,
    Box,
    Cylinder,
    ObjectShape,
    Penetration,
    offsets_from_segments,
    shape_from_config,
)

__all__ = [
    "ALIGNED",
    "BeamCaster",
    "BeamFans",
    "Box",
    "Cylinder",
    "ObjectShape",
    "Penetration",
    "offsets_from_segments",
    "shape_from_config",
]
