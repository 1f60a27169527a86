"""Viewer: a tracked run replayed in Meshcat.

- :mod:`.view` — the scene: the robot, the paths, the trihedron, the motion;
- :mod:`.camera` — where the camera looks from; :mod:`.meshes` — light robot meshes;
- :mod:`._loopback_server` — meshcat's server bound to this machine only.
"""
