"""The simulation: the scene and the liquid advanced together
(:class:`~pour_gym.sim.world.PourWorld`), and the side view that draws them for people."""
