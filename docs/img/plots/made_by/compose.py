"""Before/after composites of cvfmu's figures: the same runs drawn by the code before and after."""
import sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.image as mpimg

def compose(before, after, out, title):
    imgs = [mpimg.imread(p) if p else None for p in (before, after)]
    h = max(i.shape[0] for i in imgs if i is not None); w = sum(i.shape[1] for i in imgs if i is not None)
    fig, axes = plt.subplots(1, 2, figsize=(min(w / 110, 22), h / 110 + 0.6), layout="constrained")
    for ax, img, side in zip(axes, imgs, ("before", "after")):
        ax.axis("off")
        ax.set_title(side, fontsize=12, loc="left")
        if img is None:
            ax.text(0.5, 0.5, "no such figure", ha="center", va="center", fontsize=14, color="0.4")
        else:
            ax.imshow(img)
    fig.suptitle(title, fontsize=12)
    fig.savefig(out, dpi=110)

D = "/work/main/docs/img/plots/"
compose("res_before/twins/violation.png", "res_after/twins/violation.png", D + "twins_violation_before_after.png",
        "Baumgarte left at zero gains runs as none: after, the legend says so, with each run's method, integrator and rtol")
compose(None, "res_after/twins/energy.png", D + "twins_energy_before_after.png",
        "An energy output is drawn without a [[plots]] entry")
compose(None, "res_after/rolling_disk/path.png", D + "rolling_disk_path_before_after.png",
        "A path figure: [[plots]] with x and y (the rolling disk's track)")
compose("res_before/study/zerogains/work_precision.png", "res_after/study/zerogains/work_precision.png",
        D + "zerogains_work_precision_before_after.png",
        "A study with Baumgarte at zero gains: after, the legend (and a warning, and the table) says it is none; rtol labels at 7 pt")
