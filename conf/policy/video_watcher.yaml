# The video watcher (baselines/video_watcher): the instrument's positive control (issue 39), no
# learning. It reads only the shown video's pixels (the blue cube tracked in every rig camera: moved
# sideways in one, a push; risen in all and sideways in none, a lift) to tell the tasks apart, then lifts
# (SeeDo's pick primitive) or pushes (the push_cube oracle's motion) the cube from its own
# observations. Paired it should do what it is shown; shown the other task's video it should do
# that one instead (eval.demo=shuffled with 'benchmark_tasks="pick_cube,push_cube"').
# Family scripted: a control, not a method (no learning), in a group of its own between the methods
# and the reference rows; one word, so its label fits a one-row group in table.tex (the two-line
# "Explicit / Representation" of a lone row runs over the rule below it).
name: video_watcher
display_name: Video watcher
family: scripted
order: 0
tasks: [pick_cube, push_cube]
model:
  _target_: baselines.video_watcher.VideoWatcherPolicy
  demo_cameras: [egocentric, front, left, right]  # every rig camera: the stand-ins render them all unless demos.synth.cameras narrows them
