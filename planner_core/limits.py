"""The limits of the files people give the planner, stated once (docs/scene-format.md, "Limits").

Every size that drives memory or time has a maximum here, far beyond any real room, pick or
flight, and each is checked while loading, with one message naming the file, the field and the
limit (exit code 2): nothing the loader accepts may end in an internal error, a MemoryError or an
hour of computing. Units SI; angles in degrees as in the files.
"""

from __future__ import annotations

# ----------------------------------------------------------------------------- files
MAX_SCENE_BYTES = 20_000_000
"""Largest scene file [bytes] (20 MB; 10,000 obstacles take about 2 MB, 4 MB indented)."""
MAX_PLAN_BYTES = 1_000_000_000
"""Largest plan file ``aerial-pnp export`` reads [bytes] (a 600 s plan at 200 Hz is about 40 MB)."""
MAX_NESTING = 32
"""Deepest nesting of arrays and objects in a JSON file (a scene nests 4 deep, a plan 7)."""
MAX_INT_DIGITS = 30
"""Most digits of an integer literal (a float64 holds about 16 significant digits)."""
MAX_ITEMS = 10_000
"""Most entries of any one array or object of a scene (the obstacles are the largest)."""

# ----------------------------------------------------------------------------- scene
MAX_OBSTACLES = 10_000
"""Most obstacle boxes in a scene. The stages that look at every box do so once, compiled or
vectorised (the grid, the face points), and the others measure only the boxes near the robot
(broad phases by bounding box): ``scripts/clutter_scene.py --obstacles 10000`` plans in about 2 s
and 0.5 GB here (docs/scene-format.md, "Limits", has the figures)."""
MAX_TASKS = 50
"""Most picks and places in a scene."""
MAX_COORDINATE = 1_000.0
"""Largest magnitude of a coordinate [m] (bounds, start, end, task positions, obstacle centres): a
room within 1 km of the origin."""
MAX_SIZE = 2_000.0
"""Largest edge of an obstacle box [m] (the widest room)."""
MAX_YAW_DEG = 3_600.0
"""Largest magnitude of a yaw in a file [deg] (ten turns); the loader normalises yaws into
(-180, 180]."""
MIN_RESOLUTION = 0.01
"""Finest occupancy grid cell [m] (the robot's sphere is 0.5 m; the coarsest cell is 1 m)."""
MAX_GRID_CELLS = 4_000_000
"""Most cells of the occupancy grid (about 4 MB of booleans per layer)."""
MAX_SURFACE_POINTS = 4_000_000
"""Most points on the obstacles' faces the corridor stage sees: a lattice of half a grid cell on
each face (``pipeline.CORRIDOR_POINT_SPACING``), about 100 MB; a 40 m x 40 m slab at 0.1 m makes
1.3 million."""
CORRIDOR_POINT_SPACING = 0.5
"""Spacing of those face points in grid cells (a copy of ``pipeline.CORRIDOR_POINT_SPACING``, so
that loading a scene does not import the planner; a test keeps them equal)."""
MAX_NAME_CHARS = 100
"""Longest obstacle or task name [characters]."""
MAX_TITLE_CHARS = 200
"""Longest title [characters]."""
MAX_DESCRIPTION_CHARS = 10_000
"""Longest description [characters]."""
MAX_PATH_CHARS = 4_096
"""Longest mesh reference or ``mesh_dir`` [characters] (Linux's ``PATH_MAX``)."""

# ----------------------------------------------------------------------------- mesh obstacles
MAX_MESH_BYTES = 64_000_000
"""Largest mesh file [bytes]: an ASCII STL of about 250,000 triangles, a binary one of 1.3 million
(the face limit below refuses those after reading)."""
MAX_MESH_VERTICES = 200_000
"""Most vertices of one mesh (after trimesh merges the duplicates an STL file lists)."""
MAX_MESH_FACES = 200_000
"""Most triangles of one mesh: a CAD shelf has thousands, a decimated room scan 100,000. The
verifier's inside test of a watertight mesh costs one pass over its triangles per sample inside
its bounding box that touches nothing, so this bounds it (about 5 ms a sample here)."""
MAX_SCENE_MESH_FACES = 1_000_000
"""Most triangles of all mesh obstacles together (an obstacle counts its mesh whole, however many
obstacles share the file): the verifier holds each obstacle's triangles in world coordinates."""
MAX_MESH_SCALE = 10_000.0
"""Largest ``scale`` factor of a mesh obstacle (a file in micrometres needs 1e-6, one in
kilometres 1,000); each factor is more than 0."""
MAX_COVER_BOXES = 20_000
"""Most boxes the planner's stages see: the box obstacles plus the boxes that cover the meshes
(``meshes.cover``). Twice ``MAX_OBSTACLES``: a cover box is small, and the stages cost about
linearly in boxes (10,000 of them plan in about 2 s)."""
MAX_COVER_TESTS = 200_000_000
"""Most triangle-cell tests of all the covers together: each triangle is tested against the cells
of its bounding block in the mesh's lattice (about 1 s for 100 million here, compiled). Bounds the
voxelisation of a mesh of large slanted triangles at a fine resolution; the lattice of each mesh
obstacle is also at most ``MAX_GRID_CELLS`` cells."""

# ----------------------------------------------------------------------------- plan
MAX_PLAN_DURATION = 600.0
"""Longest plan [s] (ten minutes of flight, more than a quadcopter's battery in a room): refused
at load time when even a straight flight at full speed would last longer, and by the base
trajectory stage (exit 3) when the planned flight does."""
MAX_PLAN_SAMPLES = 60_000
"""Most samples of a plan, its duration over ``sample_dt`` (600 s at the default 0.01 s, 300 s at
the finest 0.005 s): the samples, the verifier and the plan file grow with it."""
MAX_SAMPLE_OBSTACLE_PAIRS = 100_000_000
"""Most plan samples times obstacles, the samples estimated at load time as for the plan length
(the straight tour at full speed, and each task's grip, reach and retract): 10,000 obstacles
allow a plan of about 100 s, 2,000 about 500 s. The verifier's broad phase measures only the
pairs within its horizon (the minimum clearance), so its cost grows with the obstacles near the
robot (a box listed twice is measured once). This bounds its worst case, distinct boxes stacked
along the whole flight, every one within the horizon of every sample: about 0.25 us per flying
pair and up to 7 us per near-task pair (the separating axes), so 25 s to about 10 min at this
limit, in at most about 0.3 GB (it holds ``verify_broad_phase.PAIR_CHUNK`` pairs at once)."""
MAX_GRASP_DISTANCE = 2.0
"""Farthest the base may be from the object it grasps [m] (the arm reaches 0.6 m): the straight
tour's lower bound on the flight subtracts it at each task."""
