# train.py's loop (roboreel.training.loop); a policy preset overrides what its paper says.
steps: ${oc.select:policy.train.steps,1000}          # the policy preset's (its paper's) unless set here
batch_size: ${oc.select:policy.train.batch_size,32}
checkpoint_every: 500      # last.pt is rewritten atomically every N steps and at the end
log_every: 10
seed: 0
tasks: null                # null: all ten tasks; e.g. [pick_cube]
robot_data: collected      # collected: roboreel.collect's folders (<data.root>/robot/<task>/<cond>);
                           # lerobot: their export (<data.root>/lerobot/<task>/<cond>), read through LeRobotDataset
idle_tolerance: ${oc.select:policy.train.idle_tolerance,null}  # rad: drop steps where the arm holds
                           # (targets within it of the joints, gripper unchanged, fingers still); null: keep every step
task_weights: null         # {task: w}: draw a task's steps w times as often as another's (null: every step alike)
max_episodes: null         # robot trajectories per task (null: every collected one)
demo_ids: null             # human videos per task (null: the train split, 0-79; eval ids are refused)
threads: null              # torch CPU threads (null: torch's default)
grad_clip: 1.0
out_dir: ${checkpoints_dir}/${policy.name}/${suite.train_condition}${roboreel.seed_dir:${train.seed}}  # seed 0: no subfolder; seed S: seedS/
overwrite: false           # true: move a checkpoint trained with another config aside
device: auto               # auto: cuda when available, else cpu (CUDA RNG is not checkpointed:
                           # a resumed CUDA run matches the uninterrupted one only on the CPU)
