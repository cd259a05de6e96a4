"""The video watcher: the instrument's positive control, no learning (issue 39).

It reads only the demo video's pixels to tell pick_cube from push_cube (the cube lifted off
the table, or slid along it), then does that task with scripted motion from its own
observations (proprio, object poses). A benchmark that cannot tell this row's paired cells
from its shuffled ones could not tell it of any policy.

* `watch.py`: the pixel rule (blue pixels tracked in the two side cameras);
* `motion.py`: what it does for each verdict (SeeDo's pick primitive, the push oracle's push);
* `policy.py`: the batched policy.
"""

from baselines.video_watcher.policy import VideoWatcherPolicy

__all__ = ["VideoWatcherPolicy"]
