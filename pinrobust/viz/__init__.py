"""3-D playback of a simulation in the browser (meshcat), live or as a static HTML file.

The true robot is drawn with its visual meshes and their materials (COLLADA, OBJ
or STL, lit), a translucent orange ghost shows the desired configuration of a
joint-space run, and the desired path is drawn in magenta. For a frame-position
run the guaranteed-error tube (2.24) is swept along the desired path (green) with
a ball of the bound's radius around the current desired point (green while the
bound holds, red if it is exceeded). A robot without geometry is drawn with a
sphere per joint instead of failing.

The playback is a meshcat animation, live (:func:`play`) or in a self-contained
HTML file (:func:`export_html`), with meshcat's panel to pause, scrub and change
the speed.

meshcat is an optional extra, not imported by ``import pinrobust``:
``pip install -e ".[viz]"`` (meshcat, trimesh, pycollada).
"""

from __future__ import annotations

from .meshes import load_mesh_parts
from .playback import (
           Playback,
           animation_frames,
           export_html,
           play,
           show_configuration,
           tool_frame,
)
from .scene import (
           BROKEN_RGBA,
           GHOST_RGBA,
           PATH_RGBA,
           TUBE_RGBA,
           Scene,
           pick_geometry,
           tube_mesh,
           viewer,
)

__all__ = ["Scene", "viewer", "play", "export_html", "show_configuration", "Playback", "animation_frames",
           "pick_geometry", "tool_frame", "tube_mesh", "load_mesh_parts", "GHOST_RGBA", "PATH_RGBA", "TUBE_RGBA",
           "BROKEN_RGBA"]
