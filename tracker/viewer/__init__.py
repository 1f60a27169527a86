"""Viewer: a tracked run replayed in Meshcat.

- :mod:`.view` — the scene: the robot, the paths, the trihedron, the motion;
- :mod:`.camera` — where the camera looks from; :mod:`.meshes` — light robot meshes;
- :mod:`.server` — the Meshcat server's lifetime (started, ended at exit and on SIGTERM), and
  :mod:`._loopback_server` — that server, bound to this machine only.
"""
