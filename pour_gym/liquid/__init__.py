"""The liquid: the :class:`~pour_gym.liquid.base.LiquidModel` interface, the particle liquid
(Position Based Fluids) with its numba kernels, and the reduced-order flow liquid."""
