"""Benchmark: runner overhead, serial vs workers, peak memory, and the cost of exact replay.

Printed side by side in one run (asserts nothing: timings belong in a benchmark, not in
tests), and written to results/bench/runner.txt with --out:

1. runner vs a bare ManiSkill loop: pick_cube, state-only random policy, the same bank
   entries and the same actions (the random policy's, seeded per entry), in blocks of
   rollouts on envs of their own, and in pairs of single rollouts on one env, with the
   actions asked one step a call (the worst case: each step pays the policy contract) and 8
   steps a call (a chunking policy; the same actions, drawn from the same stream);
2. serial vs `eval.executor=workers eval.workers=2` in rollouts per minute, for a
   state-only policy and a two-camera one (random actions, front + hand rendered), with
   the worker pool already started (a multirun starts it once; serial and pool runs in
   alternating pairs, their median) and from cold;
3. peak resident memory of the parent and of each worker;
4. the exact restore (reconfigure + set state) per rollout, as a share of a bare rollout: as
   ManiSkill does it, after the collector freeze the runner applies, with the robot's URDF
   parse kept (the runner's agent) beside ManiSkill's loading that re-parses it (alternating
   blocks), and without a render system (the runner's env for a policy reading no camera);
5. whether restoring without the rebuild would replay exactly (it does not on every task);
6. a process's first job beside its second: the objects left to the collector, whose full
   walk ends every restore (imports made after the job's gc freeze stay in it);
7. an env step timed alone, back to back and with a busy-wait between steps: what any pause
   between steps (the runner's own loop is one) costs the step on this machine;
8. (with --sections callgrind; valgrind, minutes) section 1's two loops counted instead of
   timed: instructions and simulated L1 misses of the same rollouts under valgrind's
   callgrind, which this VM's drifting clock does not move: for a machine whose PMU is not
   exposed (section 1 counts in hardware where it is: scripts/hwcounters.py).

    python scripts/bench_runner.py [--rollouts 40] [--repeats 8] [--pairs 120] [--steps 280] [--sections ...] [--out results/bench/runner.txt]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
REPO = Path(__file__).resolve().parents[1]
FAST = ("suite=PD", "suite.setting=clean", "eval.progress_bar=false")


def compose(*overrides):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from roboreel.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return hydra_compose("config", overrides=list(overrides))


def run_job(*overrides) -> tuple[float, list, float]:
    """One run through the real session; (wall seconds, records, CPU seconds of this process's threads).

    The CPU seconds say how many cores a serial run keeps busy: rendering (lavapipe) runs threads of
    its own, and what they take is not there for a second worker.
    """
    import resource

    from roboreel.protocol.session import RunSession

    with tempfile.TemporaryDirectory() as tmp:
        session = RunSession(compose(*FAST, *overrides, f"results_dir={tmp}"))
        t0, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
        session.execute()
        elapsed, r1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF)
        session.close()
        return elapsed, session.records.records, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime


def bare_steps(env, entry, chunk: int = 1) -> int:
    """One bare random rollout from an already restored `entry`, seeded by it (the random policy's
    actions, drawn `chunk` steps at a time as the policy draws them: the same stream either way):
    its number of steps."""
    space, n = env.action_space, 0
    rng = np.random.default_rng(entry.seed)
    while True:
        for action in rng.uniform(space.low, space.high, size=(chunk, 8)).astype(np.float32):
            _, _, terminated, truncated, _ = env.step(action)
            n += 1
            if terminated or truncated:
                return n


def bare_loop(env, bank, rollouts: int, restores: list | None = None) -> tuple[float, int]:
    """(seconds, steps) of `rollouts` random rollouts; each restore's seconds appended to `restores`."""
    from roboreel.banks import restore

    n_steps = 0
    t0 = time.perf_counter()
    for i in range(rollouts):
        entry = bank.entry(i)
        t_restore = time.perf_counter()
        restore(env, entry)
        if restores is not None:
            restores.append(time.perf_counter() - t_restore)
        n_steps += bare_steps(env, entry)
    return time.perf_counter() - t0, n_steps


def stepped_us(env, bank, rollouts: int, pause_us: float) -> float:
    """Mean us of an env step alone over random rollouts, with a busy-wait of `pause_us` between steps."""
    from roboreel.banks import restore

    space, spent, n = env.action_space, 0.0, 0
    for i in range(rollouts):
        restore(env, bank.entry(i))
        rng = np.random.default_rng(i)
        for _ in range(280):
            action = rng.uniform(space.low, space.high).astype(np.float32)
            t0 = time.perf_counter()
            env.step(action)
            t1 = time.perf_counter()
            spent, n = spent + t1 - t0, n + 1
            while time.perf_counter() - t1 < pause_us * 1e-6:
                pass
    return 1e6 * spent / n


def section_pause(args) -> list:
    """What a pause between env steps does to the steps themselves (no work is done in it)."""
    from roboreel.config import build
    from roboreel.protocol.simenvs import build_env
    from roboreel.protocol.worker import freeze_gc

    cfg = compose(*FAST, "policy=random", "task.max_episode_steps=10000")
    bank = build(cfg.bank, task="pick_cube", distract=False)
    freeze_gc()
    env = build_env(cfg, ())
    pauses = (0.0, 10.0, 30.0, 60.0)
    times: dict[float, list] = {p: [] for p in pauses}
    for k in range(6):  # rotating order: this VM's speed drifts
        for p in pauses[k % 4:] + pauses[: k % 4]:
            times[p].append(stepped_us(env, bank, 2, p))
    env.close()
    back = np.median(times[0.0])
    cells = "; ".join(f"{p:.0f} us pause: {np.median(times[p]):.0f} ({np.median(times[p]) / back:.3f}x)" for p in pauses[1:])
    return ["", "7. an env step alone (us, median of 6 blocks of 2 x 280 random pick_cube steps), back to back and with a "
            "busy-wait between steps that does no work",
            f"  back to back: {back:.0f}; {cells}",
            "  (the runner's own loop puts ~25-40 us between steps for a policy answering one action at a time)"]


def restore_ms(env, bank, n: int = 20) -> float:
    from roboreel.banks import restore

    t0 = time.perf_counter()
    for i in range(n):
        restore(env, bank.entry(i))
    return 1e3 * (time.perf_counter() - t0) / n


@contextlib.contextmanager
def maniskill_agent_loading(env):
    """ManiSkill's own agent loading (the URDF re-parsed on every reconfigure) in place of the
    runner's agent, which keeps the parse (roboreel.tasks.robot.ParsedOnce)."""
    from mani_skill.agents.robots.panda.panda import Panda

    agent = type(env.unwrapped.agent)
    agent._load_articulation, agent._controller_configs = Panda._load_articulation, Panda._controller_configs
    try:
        yield
    finally:
        del agent._load_articulation, agent._controller_configs


def restore_ms_paired(env, bank, blocks: int = 12) -> tuple[float, float]:
    """Median ms a restore with the parse kept and with ManiSkill's loading, in alternating
    blocks on the same env (this VM's speed drifts within minutes)."""
    kept, parsed = [], []
    for k in range(2 * blocks):
        if k % 2 == (k // 2) % 2:
            with maniskill_agent_loading(env):
                parsed.append(restore_ms(env, bank, 8))
        else:
            kept.append(restore_ms(env, bank, 8))
    return float(np.median(kept)), float(np.median(parsed))


def replay_without_rebuild_is_exact(task: str, steps: int = 60) -> bool:
    """Entries 0-3 replayed after a rebuild and after a plain set-state: the same final states?"""
    from roboreel.banks import EvaluationBank
    from roboreel.protocol.simenvs import state_sha256
    from roboreel.tasks import make_env

    bank, env = EvaluationBank(task, False), make_env(task, max_episode_steps=steps)

    def final(i: int, reconfigure: bool) -> str:
        e = bank.entry(i)
        env.reset(seed=e.seed, options=dict(reconfigure=reconfigure, reset_to_env_states=dict(env_states=e.state_dict())))
        rng = np.random.default_rng(e.seed)
        for _ in range(steps):
            env.step(rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32))
        return state_sha256(env.unwrapped.get_state_dict())

    rebuilt = [final(i, True) for i in (2, 0, 3, 1)]
    kept = [final(i, False) for i in (2, 0, 3, 1)]
    env.close()
    return rebuilt == kept


def runner_loop(cfg, rollouts: int, folder: str) -> tuple[float, list, float]:
    """The runner's own loop (the serial executor's worker writing a record log); (seconds, records, build s)."""
    from roboreel.protocol.cell import run_plan
    from roboreel.protocol.records import RecordLog
    from roboreel.protocol.worker import RolloutWorker

    t0 = time.perf_counter()
    worker = RolloutWorker(cfg, dict(task="pick_cube", suite="PD-clean", policy="random", config_hash="bench"))
    build_s = time.perf_counter() - t0
    log = RecordLog(Path(folder) / "run0.jsonl", "bench")
    t0 = time.perf_counter()
    for record in worker.run(run_plan(0, rollouts, 3, with_demos=False)):
        log.append(record)
    elapsed = time.perf_counter() - t0
    log.close()
    worker.close()
    return elapsed, log.records, build_s


def rollout_pairs(cfg, bank, pairs: int, chunk: int = 1) -> tuple[dict, dict, str]:
    """One rollout through the runner, then the same entry by the bare loop on the runner's own env
    (order alternating), `pairs` times: (measure -> per-pair runner / bare ratios, measure -> (runner
    total, bare total), what the hardware counts cover or why there are none). A pair takes under a second,
    shorter than the VM's drift; one env, so both loops run on the same scene and memory. The
    measures: wall time; this thread's CPU time (the simulation runs in it: what the VM's neighbours
    take from the wall clock is not in it); and its hardware counts where the machine exposes them."""
    from hwcounters import CountersUnavailable, ThreadCounters

    from roboreel.banks import restore
    from roboreel.protocol.cell import run_plan
    from roboreel.protocol.records import RecordLog
    from roboreel.protocol.worker import RolloutWorker

    cfg = compose(*FAST, "policy=random", f"policy.model.chunk={chunk}",
                  f"task.max_episode_steps={cfg.task.max_episode_steps}") if chunk != 1 else cfg
    worker = RolloutWorker(cfg, dict(task="pick_cube", suite="PD-clean", policy="random", config_hash="bench"))
    env = worker.envs.envs[0]
    try:
        counters = ThreadCounters()
        scope = f"hardware counts: this thread, {counters.scope}"
    except CountersUnavailable as exc:
        counters, scope = None, f"no hardware counts: {exc}"

    def now() -> dict:
        return {"wall": time.perf_counter(), "thread CPU": time.thread_time(), **(counters.read() if counters else {})}

    ratios, totals = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        log = RecordLog(Path(tmp) / "run0.jsonl", "bench")
        plan = run_plan(0, 20, 3, with_demos=False)  # the protocol's 20 entries of run 0, round again
        for k in range(pairs + 1):
            spec = plan[k % len(plan)]
            used = {}
            for which in (("runner", "bare") if k % 2 else ("bare", "runner")):
                t0 = now()
                if which == "runner":
                    (record,) = worker.run([spec])
                    log.append(record)
                else:
                    entry = bank.entry(spec.bank_entry)
                    restore(env, entry)
                    steps = bare_steps(env, entry, chunk)
                used[which] = {m: v - t0[m] for m, v in now().items()}
            assert record.steps == steps  # the same episode
            if k:  # the first pair warms both up
                for m, r in used["runner"].items():
                    ratios.setdefault(m, []).append(r / used["bare"][m])
                    run_t, bare_t = totals.get(m, (0.0, 0.0))
                    totals[m] = (run_t + r, bare_t + used["bare"][m])
        log.close()
    if counters:
        counters.close()
    worker.close()
    return ratios, totals, scope


def pair_rows(ratios: dict, totals: dict, scope: str, measures=None) -> list[str]:
    """Section 1's rows for `rollout_pairs`' measures: the totals' ratio, then the per-pair spread."""
    rows = []
    for m in measures or ratios:
        unit = " (s)" if m in ("wall", "thread CPU") else ""
        run_t, bare_t = totals[m]
        name = f"{m + (' time' if unit else '')}, all pairs{unit}"
        timed = m in ("wall", "thread CPU", "cycles")  # what the 1.02 target is about; misses say why
        rows += [f"{name:34s}{run_t:10.4g}{bare_t:12.4g}{run_t / bare_t:8.4f}",
                 *per_pair(ratios[m], target=timed, digits=3 if timed else 4)]
    return rows + [f"  ({scope})"]


def per_pair(ratios, target: bool = True, digits: int = 3) -> list[str]:
    """The per-pair ratios' median (quartiles) and mean +- SEM lines: how far this VM's drift
    leaves the ratio uncertain."""
    from scipy import stats

    q1, med, q3 = np.percentile(ratios, [25, 50, 75])
    return [f"{'per pair: median (quartiles)':34s}{'':22s}{med:8.{digits}f}   ({q1:.{digits}f}-{q3:.{digits}f}"
            f"{'; target <= 1.02' if target else ''})",
            f"{'per pair: mean +- SEM':34s}{'':22s}{np.mean(ratios):8.{digits}f} +- {stats.sem(ratios):.{digits}f}"]


def section_overhead(args) -> tuple[list, list]:
    from roboreel.config import build
    from roboreel.protocol.simenvs import build_env
    from roboreel.protocol.worker import freeze_gc

    cfg = compose(*FAST, "policy=random", f"task.max_episode_steps={args.steps}")
    bank = build(cfg.bank, task="pick_cube", distract=False)
    env = build_env(cfg, (), render=True)  # ManiSkill's default: a render system in every scene
    bare_loop(env, bank, 1)  # warm-up
    with maniskill_agent_loading(env):
        unfrozen = restore_ms(env, bank)
    env.close()
    del env
    freeze_gc()
    env = build_env(cfg, (), render=True)
    frozen, frozen_parsed = restore_ms_paired(env, bank)
    env.close()
    env = build_env(cfg, ())  # the runner's env for a state-only policy: no render system
    unrendered = restore_ms(env, bank)
    env.close()
    del env

    in_loop: list = []  # the bare loop's own restores, timed in its rollouts

    def bare(n: int) -> tuple[float, int]:
        # Built as the runner builds its env (after the same freeze) and closed after: an env built
        # before the freeze has its scene out of every collection's walk, an advantage the
        # runner's env never has (it made the bare loop look 5 % faster, which is no overhead).
        freeze_gc()
        env = build_env(cfg, ())
        try:
            return bare_loop(env, bank, n, in_loop)
        finally:
            env.close()

    # This VM's speed drifts by 10-20 % within minutes (measured: the same 20 bare rollouts 13.2-17.3 s),
    # so best-of-N over long runs measures the drift. Short blocks instead, the two loops back to back
    # in alternating order, and the median of the per-pair ratios with its quartiles.
    ratios, runner_t, bare_t = [], [], []
    block = max(1, args.rollouts // args.repeats)
    for k in range(args.repeats * 2):
        if k % 2:
            t_bare, n_bare = bare(block)
        with tempfile.TemporaryDirectory() as tmp:
            t_run, recs, build_s = runner_loop(cfg, block, tmp)
        if not k % 2:
            t_bare, n_bare = bare(block)
        assert sum(r.steps for r in recs) == n_bare  # same episodes, same lengths
        runner_t.append(t_run)
        bare_t.append(t_bare)
        ratios.append(t_run / t_bare)
    t_run, t_bare = sum(runner_t), sum(bare_t)
    per = t_bare / (block * len(bare_t))
    one = [f"1. pick_cube, state-only random policy: {len(ratios)} pairs of {block}-rollout blocks x "
           f"{n_bare // block} steps, back to back, alternating which goes first (the runner's env and "
           f"policy build, {build_s:.1f} s once a run, apart)",
           f"{'':34s}{'runner':>10s}{'bare loop':>12s}{'ratio':>8s}",
           f"{'wall time, all blocks (s)':34s}{t_run:10.3f}{t_bare:12.3f}{t_run / t_bare:8.3f}",
           *per_pair(ratios),
           f"{'env steps / s':34s}{n_bare * len(ratios) / t_run:10.1f}{n_bare * len(ratios) / t_bare:12.1f}"]
    # Hardware counts, where the machine has them: the instructions do not move with the VM's
    # neighbours, and the cycles and L1 misses say where the time beyond them goes.
    ratios, totals, scope = rollout_pairs(cfg, bank, args.pairs)
    one += [f"  and {args.pairs} pairs of single rollouts on the runner's own env, alternating:",
            *pair_rows(ratios, totals, scope)]
    # A learned policy answers a chunk a call: the same random actions drawn 8 steps a call (one
    # stream, so the same episodes) price the per-call policy contract apart from the per-step loop.
    ratios, totals, scope = rollout_pairs(cfg, bank, args.pairs, chunk=8)
    one += [f"  and {args.pairs} pairs with the same actions drawn 8 steps a call (a policy answering 8-step chunks):",
            *pair_rows(ratios, totals, scope, [m for m in ratios if m != "wall"])]
    four = ["", "4. exact restore (reconfigure + set state), per rollout",
            f"{'':40s}{'ms':>10s}{'% of a bare rollout':>22s}",
            f"{'  ManiSkill as it is (rendered)':40s}{unfrozen:10.1f}{100 * unfrozen / 1e3 / per:21.1f}%",
            f"{'  after gc.freeze':40s}{frozen_parsed:10.1f}{100 * frozen_parsed / 1e3 / per:21.1f}%",
            f"{'  + the URDF parse kept':40s}{frozen:10.1f}{100 * frozen / 1e3 / per:21.1f}%",
            f"{'  + no render system (runner, no camera)':40s}{unrendered:10.1f}"
            f"{100 * unrendered / 1e3 / per:21.1f}%   (target <= 5%)",
            f"{'  in the bare loop of section 1':40s}{1e3 * np.mean(in_loop):10.1f}"
            f"{100 * np.mean(in_loop) / per:21.1f}%   (the same rollouts' own restores)",
            f"  (a bare rollout here: {1e3 * per:.0f} ms, its restore included; the rows above "
            "are timed apart from it, the last one within it)"]
    return one, four


def _spin(n: int) -> float:
    """Seconds of a pure-Python busy loop (no memory traffic to speak of)."""
    t0, x = time.perf_counter(), 0
    for i in range(n):
        x += i * i % 7
    return time.perf_counter() - t0


def parallel_capacity(repeats: int = 5, n: int = 5_000_000) -> tuple[float, float, float]:
    """How much of a second core this machine gives now: the work two busy processes do in parallel
    over what one does alone, alternately (median, min, max). A VM's second vCPU may be a hyperthread
    sibling, or shared with its neighbours; the state-only speed-up (one core busy serial) cannot
    pass it."""
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [1, 1])  # both started
        caps = []
        for _ in range(repeats):
            one = pool.apply(_spin, (n,))
            t0 = time.perf_counter()
            pool.map(_spin, [n, n], chunksize=1)
            caps.append(2 * one / (time.perf_counter() - t0))
    return float(np.median(caps)), min(caps), max(caps)


def section_workers(args, out: list) -> None:
    from roboreel.protocol.pool import _POOLS, discard_pool, peak_rss_mb

    rows = []
    for name, extra, n in (("state-only", (), args.rollouts),
                           ("two cameras", ("+policy.model.cameras=[front,hand]",), args.cam_rollouts)):
        common = ("policy=random", f"eval.rollouts={n}", f"task.max_episode_steps={args.cam_steps if extra else args.steps}", *extra)
        pool = (*common, "eval.executor=workers", "eval.workers=2")
        discard_pool(2)
        t_cold, b, _ = run_job(*pool)
        # One timing of each moves with the VM's drift by more than the speed-up's margin: serial and
        # warm-pool runs in alternating order, each pair's ratio, and their median.
        serial, warm, busy = [], [], []
        for k in range(args.worker_repeats):
            for which in (("serial", "pool") if k % 2 == 0 else ("pool", "serial")):
                t, recs, cpu = run_job(*(common if which == "serial" else pool))
                assert sorted(r.action_sha256 for r in recs) == sorted(r.action_sha256 for r in b)  # the same actions
                (serial if which == "serial" else warm).append(t)
                if which == "serial":
                    busy.append(cpu / t)
        speedups = [s_t / w_t for s_t, w_t in zip(serial, warm, strict=True)]
        rows.append((name, n, 60 * n / np.median(serial), 60 * n / np.median(warm), np.median(speedups),
                     (min(speedups), max(speedups)), 60 * n / t_cold, np.median(busy)))
        rss = list(_POOLS[2].peak_rss_mb)
    out += ["", f"2. serial vs eval.executor=workers eval.workers=2 on pick_cube (rollouts / min, medians of "
                f"{args.worker_repeats} alternating serial / warm-pool pairs; same actions checked)",
            f"{'':14s}{'rollouts':>9s}{'serial':>9s}{'workers':>9s}{'speed-up':>9s}{'(range)':>14s}{'workers cold':>14s}"
            f"{'speed-up':>9s}{'serial: cores busy':>20s}"]
    for name, n, s, w, up, (lo, hi), c, busy in rows:
        out.append(f"{name:14s}{n:9d}{s:9.1f}{w:9.1f}{up:8.2f}x{f'({lo:.2f}-{hi:.2f})':>14s}{c:14.1f}{c / s:8.2f}x"
                   f"{busy:20.2f}   (target >= 1.8x warm; {os.cpu_count()} cores here)")
    cap, lo, hi = parallel_capacity()
    out += [f"  this machine's {os.cpu_count()} cores now: two busy Python processes do {cap:.2f}x ({lo:.2f}-{hi:.2f}) the "
            "work of one (what the state-only speed-up, one core busy serial, cannot pass)"]
    out += ["", "3. peak resident memory (MB)",
            f"  parent {peak_rss_mb():.0f}; workers " + ", ".join(f"{m:.0f}" for m in rss) + "   (target <= 1024 a worker)"]
    discard_pool(2)


FIRST_JOBS = """
import gc, json, sys, time
sys.path.insert(0, sys.argv[1])
from scripts.bench_runner import FAST, compose
from roboreel.protocol.cell import run_plan
from roboreel.protocol.worker import RolloutWorker
walk, started = [0.0, 0], [0.0]
def timed(phase, info):
    if phase == "start":
        started[0] = time.perf_counter()
    elif info["generation"] == 2:
        walk[0] += time.perf_counter() - started[0]; walk[1] += 1
gc.callbacks.append(timed)
cfg = compose(*FAST, "policy=random", "task.max_episode_steps=%d")
for job in range(2):
    worker = RolloutWorker(cfg, dict(task="pick_cube", suite="PD-clean", policy="random", config_hash="bench"))
    tracked, walk[:] = len(gc.get_objects()), [0.0, 0]
    t0 = time.perf_counter()
    list(worker.run(run_plan(0, %d, 3, with_demos=False)))
    print(json.dumps(dict(job=job, tracked=tracked, walk_ms=1e3 * walk[0] / max(walk[1], 1), s=time.perf_counter() - t0)))
    worker.close()
"""


CALLGRIND = """
import os, subprocess, sys, tempfile
from pathlib import Path
import numpy as np, torch
sys.path.insert(0, sys.argv[2]); sys.path.insert(0, sys.argv[2] + "/scripts")
torch.set_num_threads(1)
from bench_runner import FAST, bare_steps, compose
from roboreel.banks import restore
from roboreel.protocol.cell import run_plan
from roboreel.protocol.records import RecordLog
from roboreel.protocol.worker import RolloutWorker, freeze_gc
from roboreel.config import build
from roboreel.protocol.simenvs import build_env
mode, n = sys.argv[1], %d
cfg = compose(*FAST, "policy=random", "task.max_episode_steps=%d")
count = lambda on: subprocess.run(["callgrind_control", f"--instr={on}", str(os.getpid())], capture_output=True, check=True)
if mode == "bare":  # section 1's bare loop, on entries 1..n after one warm-up rollout on entry 0
    bank = build(cfg.bank, task="pick_cube", distract=False)
    freeze_gc()
    env = build_env(cfg, ())
    for i in range(n + 1):
        if i == 1:
            count("on")
        entry = bank.entry(i)
        restore(env, entry)
        bare_steps(env, entry)
else:  # the runner's own loop writing a record log, the same entries
    worker = RolloutWorker(cfg, dict(task="pick_cube", suite="PD-clean", policy="random", config_hash="bench"))
    log = RecordLog(Path(tempfile.mkdtemp()) / "run0.jsonl", "bench")
    plan = list(run_plan(0, n + 1, 3, with_demos=False))
    for i, part in enumerate((plan[:1], plan[1:])):
        if i:
            count("on")
        for record in worker.run(part):
            log.append(record)
count("off")
"""


def section_callgrind(args) -> list:
    """Section 1's loops under callgrind: instructions and L1 misses of the same rollouts, runner / bare."""
    import re
    import shutil
    import subprocess
    import sys

    head = ["", f"8. section 1's loops counted under valgrind's callgrind (pick_cube, random, entries 1-{args.callgrind_rollouts}"
                f" x {args.steps} steps after a warm-up rollout; instructions and simulated L1 misses, not time)"]
    if not shutil.which("valgrind"):
        return head + ["  skipped: valgrind is not installed (apt-get install valgrind)"]
    counts = {}
    for mode in ("bare", "runner"):
        with tempfile.TemporaryDirectory() as tmp:
            proc = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no", "--cache-sim=yes",
                                   f"--callgrind-out-file={tmp}/cg.out", sys.executable, "-c",
                                   CALLGRIND % (args.callgrind_rollouts, args.steps), mode, str(REPO)],
                                  capture_output=True, text=True, cwd=REPO, check=True)
        counts[mode] = {k: int(re.search(rf"== {k}\s*(?:refs|misses):\s*([\d,]+)", proc.stderr).group(1).replace(",", ""))
                        for k in ("I", "I1", "D1")}
    rows = [f"{'':34s}{'runner':>16s}{'bare loop':>16s}{'ratio':>8s}"]
    for key, name in (("I", "instructions"), ("I1", "L1 instruction misses"), ("D1", "L1 data misses")):
        r, b = counts["runner"][key], counts["bare"][key]
        rows.append(f"{name:34s}{r:16,d}{b:16,d}{r / b:8.4f}")
    return head + rows


def section_first_job(args) -> list:
    """A process's first job vs its second: objects left to the collector, and its full walk per restore."""
    import json
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", FIRST_JOBS % (args.steps, args.first_rollouts), str(REPO)],
                          capture_output=True, text=True, check=True, cwd=REPO)
    jobs = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    out = ["", f"6. a process's first job vs its second (pick_cube, random, {args.first_rollouts} rollouts each, one process)",
           f"{'':14s}{'tracked objects':>16s}{'full gc walk / restore (ms)':>29s}{'wall (s)':>10s}"]
    for j in jobs:
        out.append(f"{'job ' + str(j['job']):14s}{j['tracked']:16d}{j['walk_ms']:29.1f}{j['s']:10.2f}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=20)
    ap.add_argument("--steps", type=int, default=280)
    ap.add_argument("--cam-rollouts", type=int, default=8)
    ap.add_argument("--cam-steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=4, help="section 1: pairs of blocks = 2 x repeats")
    ap.add_argument("--pairs", type=int, default=120, help="section 1: pairs of single rollouts on one env")
    ap.add_argument("--worker-repeats", type=int, default=3, help="section 2: serial / warm-pool pairs")
    ap.add_argument("--first-rollouts", type=int, default=10, help="section 6: rollouts of each job")
    ap.add_argument("--callgrind-rollouts", type=int, default=1, help="section 8: rollouts counted (minutes each)")
    ap.add_argument("--sections", default="overhead,workers,rebuild,firstjob,pause",
                    help="comma list of overhead, workers, rebuild, firstjob, pause, callgrind (not by default)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    todo = set(args.sections.split(","))
    out = [f"# python scripts/bench_runner.py --sections {args.sections}, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores"]
    one, four = section_overhead(args) if "overhead" in todo else ([], [])
    out += one
    if "workers" in todo:
        section_workers(args, out)
    out += four
    if "rebuild" in todo:
        out += ["", "5. restoring without the rebuild (reset + set state, no reconfigure): exact replay?"]
        for task in ("pick_cube", "close_drawer", "bowl_in_plate"):
            out.append(f"  {task:16s}{'exact' if replay_without_rebuild_is_exact(task) else 'NOT exact: the rebuild stays'}")
    if "firstjob" in todo:
        out += section_first_job(args)
    if "pause" in todo:
        out += section_pause(args)
    if "callgrind" in todo:
        out += section_callgrind(args)
    text = "\n".join(out)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
