# The protocol (SPEC section 6): 3 runs x 20 rollouts per cell.
run: 0                 # which evaluation run this job is (0, 1, 2; >= 3 uses bank entries 60+)
runs: 3                # the protocol's run count: incomplete cells are flagged against it
rollouts: 20           # rollouts per run; rollout i of run k starts from bank entry 20k + i
stop_on_success: true  # end an episode at its first success (success == final success)
progress_bar: true
demo: paired           # paired | shuffled (another task's video, same id) | blank (black, same length)
demo_pool: null        # shuffled: the tasks whose videos are shown, e.g. [pick_cube,push_cube]; null: the policy checkpoint's training tasks where it names two or more, else benchmark_tasks
executor: serial       # serial (the reference) | workers (eval.workers processes) | gpu (ManiSkill GPU sim)
workers: auto          # executor=workers: processes, or auto (the free cores); never changes a record
retry_errors: false    # true: the run's policy_error / env_error rollouts run again (their records kept in run<K>.jsonl.<time>.errors)
save_videos: 0         # the first K rollouts of each run as MP4 (cameras beside the demo) + the cell's contact sheet: <cell>/videos/
camera_render: on_demand  # on_demand: a camera is rendered when the policy, a filmed rollout or the recorder reads it | every_step (ManiSkill's way); never changes a record
