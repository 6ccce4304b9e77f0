#!/bin/sh
# Container entrypoint: `planner|bridge|demo [ARGS...]` starts that program with ARGS passed through
# (ROS arguments included: `planner --ros-args -p method:=353`); any other command runs as given.
set -eu

usage() {
  cat <<'USAGE'
usage: IMAGE planner|bridge|demo [ARGS...]
  planner  5-B-5 trajectory planner node   (waypoints -> planned_trajectory)
  bridge   PyBullet youBot arm simulation  (planned_trajectory -> joint_states)
  demo     plan a demo trajectory and write its figures
ARGS go to the program, e.g. `planner --ros-args -p method:=353`; any other command runs as given.
USAGE
}

command=${1:-help}
[ "$#" -gt 0 ] && shift
case "$command" in
  planner) exec planner_node "$@" ;;
  bridge) exec bridge_node "$@" ;;
  demo) exec fivebfive_demo "$@" ;;
  help | -h | --help) usage ;;
  *) exec "$command" "$@" ;;
esac
