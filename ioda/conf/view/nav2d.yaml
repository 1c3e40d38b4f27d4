# nav2d in the window: the plane, the subgoals in order, the robot's path.
_target_: ioda.play.views.nav2d.Nav2DView
size: 480             # pixels of the env's picture (scaled to the window)
