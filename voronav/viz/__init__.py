"""Pictures: top-down maps, RVG overlays, trajectories and egocentric frames."""

