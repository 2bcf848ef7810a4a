"""The physical world: container geometry, the catalogs, poses, the PyBullet scene, and the world
that advances the scene and the liquid together."""
