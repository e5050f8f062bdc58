"""Speed against references measured in the same run (absolute rates drift 1.5-2x on a shared machine).

=====================  ======================================================================================
module                 measures (reference in the same run)
=====================  ======================================================================================
``env_step``           raw ``env.unwrapped.step`` of ScaraRRP-v0 (Pendulum-v1)
``vector_env``         the batched env at N = 1 to 16384, SB3 PPO's FPS on it (SyncVectorEnv, DummyVecEnv)
``baseline``           a 5 s paper episode with ``rbf-fuzzy-vsc`` and its per-step costs (5 s simulated)
``sb3_fps``            SB3 PPO, SAC, TD3 training FPS (the same on Pendulum-v1)
``evaluate``           the benchmark's default run with ``--workers 2`` (``--workers 1``)
``observation_noise``  the batched env with observation noise (without noise)
``sweep``              Ray Tune's overhead per trial, the full RL sweep projected on 1, 8, 64 machines
``run_all``            the first five, into ``benchmarks/README.md`` (``sarf-bench``)
=====================  ======================================================================================

Each is ``python -m sarf_gym.benchmarks.NAME`` (``--help`` lists its flags), and ``benchmarks/bench_NAME.py``
in a checkout. Nothing here is imported by the rest of the package.
"""
