"""Built-in ObjectNav simulator: ProcTHOR houses, procedural generator, ray-cast renderer, environment, episodes."""

