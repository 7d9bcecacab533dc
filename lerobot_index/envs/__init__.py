"""robosuite dexterous env wrappers for LeRobot (GR-1 + FDH-6 / Inspire) and the reach/grasp/task funnel."""
