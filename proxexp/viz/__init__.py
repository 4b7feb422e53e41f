"""Pictures of what the simulation does: the top-down view of hand, beams, object and belief."""

from proxexp.viz.topdown import SceneArtists, capsule_outline, draw_scene

__all__ = ["SceneArtists", "capsule_outline", "draw_scene"]
