"""Motion planning: the seed §V recipes as waypoint plans (recipes), layout choices (layout) and
time-parameterised joint trajectories (trajectory). Pure functions of plain data."""
