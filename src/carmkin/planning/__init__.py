"""Collision-free motion between configurations: certified checks of joint-space motions
(:mod:`~carmkin.planning.motion`), OMPL planning around the table (:mod:`~carmkin.planning.planner`), time
parametrisation under joint limits (:mod:`~carmkin.planning.timing`), the named clinical views
(:mod:`~carmkin.planning.views`) and their settings (:mod:`~carmkin.planning.settings`)."""
