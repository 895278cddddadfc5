"""Bitwise comparison of two tdek output directories: every snapshot dataset and header
attribute, accreted.h5 and evolution.csv (copy of /work/ref/compare.py). Usage:
bitwise_compare.py DIR_A DIR_B [--ignore-attribute NAME ...]

An attribute named with --ignore-attribute (e.g. CodeVersion, which names the build) is
left out of the comparison."""
import sys, glob, os, h5py, numpy as np
args = sys.argv[1:]
ignored = {args[i + 1] for i, a_ in enumerate(args) if a_ == "--ignore-attribute"}
a, b = [x for i, x in enumerate(args) if x != "--ignore-attribute" and (i == 0 or args[i - 1] != "--ignore-attribute")][:2]
bad = 0
snaps = sorted(os.path.basename(p) for p in glob.glob(f"{a}/snap_*.h5"))
assert snaps == sorted(os.path.basename(p) for p in glob.glob(f"{b}/snap_*.h5")), "snapshot lists differ"
# accreted.h5 (scene tde) and relaxed_star.h5 (scene relax) where either side has them
extra = [x for x in ("accreted.h5", "relaxed_star.h5") if os.path.exists(f"{a}/{x}") or os.path.exists(f"{b}/{x}")]
for s in snaps + extra:
    with h5py.File(f"{a}/{s}") as fa, h5py.File(f"{b}/{s}") as fb:
        def walk(ga, gb, path):
            global bad
            for k in (set(ga.attrs) | set(gb.attrs)) - ignored:
                va, vb = ga.attrs.get(k), gb.attrs.get(k)
                if not np.array_equal(np.asarray(va), np.asarray(vb)):
                    print(f"{s}:{path}@{k}: {va!r} != {vb!r}"); bad += 1
            for k in set(ga) | set(gb):
                if k not in ga or k not in gb:
                    print(f"{s}:{path}/{k} missing on one side"); bad += 1; continue
                if isinstance(ga[k], h5py.Group):
                    walk(ga[k], gb[k], path + "/" + k)
                else:
                    x, y = ga[k][()], gb[k][()]
                    if x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
                        d = np.max(np.abs(x.astype(float) - y.astype(float))) if x.shape == y.shape else None
                        print(f"{s}:{path}/{k}: differs (max |diff| {d})"); bad += 1
                    for key in set(ga[k].attrs) | set(gb[k].attrs):
                        if not np.array_equal(np.asarray(ga[k].attrs.get(key)), np.asarray(gb[k].attrs.get(key))):
                            print(f"{s}:{path}/{k}@{key} differs"); bad += 1
        walk(fa, fb, "")
ea, eb = open(f"{a}/evolution.csv").read(), open(f"{b}/evolution.csv").read()
if ea != eb:
    print("evolution.csv differs"); bad += 1
print(f"{a} vs {b}: {len(snaps)} snapshots, {'IDENTICAL' if bad == 0 else str(bad) + ' differences'}")
sys.exit(1 if bad else 0)
