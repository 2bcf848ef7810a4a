"""The physical world: container geometry, the catalogs, poses and the PyBullet scene."""
