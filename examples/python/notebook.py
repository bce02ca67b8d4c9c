# %% [markdown]
# # skytrack from Python: load, override, run, plot, compare
#
# A notebook in percent format (cells start with `# %%`): open it in VS Code, Spyder or
# Jupyter (with jupytext), or run it whole with `python examples/python/notebook.py`, which
# saves the figure to `notebook-error.png`.

# %%
import matplotlib

matplotlib.use("Agg")  # no display needed; drop this line in a notebook
import matplotlib.pyplot as plt

import skytrack

# %% [markdown]
# Load the embedded default scenario (a rendered city run) and fly the UAV higher, by the same
# key path `skytrack run --set` and the studies' axes use.

# %%
scenario = skytrack.Scenario.default().set("uavs[0].altitude_m", 70)
print(scenario, scenario.trackers)

# %%
run = skytrack.run(scenario, seed=1, trackers=["lqr", "kf", "dg1", "dg2"])
steps = run.steps
steps.head()

# %% [markdown]
# The tracking error d_k of every tracker over time.

# %%
fig, ax = plt.subplots(figsize=(8, 4))
for name, rows in steps.groupby("tracker", sort=False):
    ax.plot(rows.t_s, rows.error_m, label=name)
ax.set_xlabel("t (s)")
ax.set_ylabel("error d (m)")
ax.set_title("default scenario at 70 m, seed 1")
ax.legend()
fig.savefig("notebook-error.png", dpi=100)

# %% [markdown]
# Compare them: mean error, realised cost and η against the LQR (3.26), from `summary.json`.

# %%
for t in run.summary["trackers"]:
    print(f"{t['name']:<8} mean d {t['error']['mean_m']:6.2f} m   cost {t['cost']:10.1f}   "
          f"η vs lqr {t.get('eta_vs_lqr')}")

# %% [markdown]
# One seed is an anecdote: a study gives intervals over seeds (see `small_study.py`).
