"""Print the Runge-Kutta tableaux the native runtime uses as C data (17 significant digits,
which round-trips every double): Kutta-Merson from cvfmu.engine.integrators, RK45 and DOP853 from
scipy's own classes, and for each the cvfmu_tableau entry of cvfmu_rk.h that says how the
step uses it (which stages the error estimate sums; whether the post-step hook runs before
the last stage, as cvfmu.engine.integrators._ImposeBeforeLastStage does for Kutta-Merson).
Run: python tests/native_harness/print_tableaux.py > src/cvfmu/native/runtime/cvfmu_tableaux.h
"""
import numpy as np
import scipy
from scipy.integrate import DOP853, RK45

from cvfmu.engine.integrators import INTEGRATORS, KuttaMerson, _ImposeBeforeLastStage


def arr(name, values):
    values = np.asarray(values, dtype=float)
    width = values.shape[1] if values.ndim == 2 else 3  # a matrix prints one row a line
    values = values.ravel()
    body = ",\n    ".join(", ".join(f"{v:.17g}" for v in values[i:i + width])
                          for i in range(0, values.size, width))
    return f"static const double {name}[{values.size}] = {{\n    {body}\n}};\n"


def entry(name, tag, cls, e, e3):
    """The cvfmu_tableau of integrator `name` (its arrays printed as cvfmu_<tag>_*)."""
    hooked_first = issubclass(INTEGRATORS[name], _ImposeBeforeLastStage)
    s = cls.n_stages
    # _ImposeBeforeLastStage's error estimate sums E[:s]: f(t + h, y_new) is made after it
    error_stages = s if hooked_first else s + 1
    return (f"    {{\"{name}\", CVFMU_{tag.upper()}_STAGES, CVFMU_{tag.upper()}_ERROR_ORDER, "
            f"cvfmu_{tag}_A, cvfmu_{tag}_B, cvfmu_{tag}_C,\n     cvfmu_{tag}_{e}, "
            f"{f'cvfmu_{tag}_{e3}' if e3 else 'NULL'}, {error_stages}, {int(hooked_first)}}},")


def main():
    print("/* Runge-Kutta tableaux as data, printed by tests/native_harness/print_tableaux.py")
    print(f" * from cvfmu.engine.integrators.KuttaMerson and scipy {scipy.__version__}'s RK45 and DOP853")
    print(" * (17 significant digits: every coefficient is the same double as in Python).")
    print(" * A is row-major n_stages x n_stages; E has n_stages + 1 entries (the last weighs")
    print(" * f(t + h, y_new)). CVFMU_TABLEAUX, indexed by enum cvfmu_integrator, says how the")
    print(" * engine uses each (cvfmu_tableau in cvfmu_rk.h). Included by cvfmu_rk.c only. */")
    print("#ifndef CVFMU_TABLEAUX_H\n#define CVFMU_TABLEAUX_H\n")
    print('#include <stddef.h>\n\n#include "cvfmu_rk.h"\n')
    for tag, cls in (("KM", KuttaMerson), ("RK45", RK45)):
        s = cls.n_stages
        print(f"#define CVFMU_{tag}_STAGES {s}")
        print(f"#define CVFMU_{tag}_ERROR_ORDER {cls.error_estimator_order}")
        A = np.zeros((s, s))  # scipy's RK45.A is 6 x 5: pad to n_stages x n_stages
        A[:, :np.asarray(cls.A).shape[1]] = np.asarray(cls.A)[:s]
        print(arr(f"cvfmu_{tag.lower()}_A", A))
        print(arr(f"cvfmu_{tag.lower()}_B", cls.B))
        print(arr(f"cvfmu_{tag.lower()}_C", cls.C))
        print(arr(f"cvfmu_{tag.lower()}_E", cls.E))
    s = DOP853.n_stages
    print(f"#define CVFMU_DOP853_STAGES {s}")
    print(f"#define CVFMU_DOP853_ERROR_ORDER {DOP853.error_estimator_order}")
    assert DOP853.A.shape == (s, s)
    print(arr("cvfmu_dop853_A", DOP853.A))
    print(arr("cvfmu_dop853_B", DOP853.B))
    print(arr("cvfmu_dop853_C", DOP853.C))
    print(arr("cvfmu_dop853_E3", DOP853.E3))
    print(arr("cvfmu_dop853_E5", DOP853.E5))
    print("/* in the order of enum cvfmu_integrator */")
    print(f"static const cvfmu_tableau CVFMU_TABLEAUX[{len(('km', 'rk45', 'dop853'))}] = {{")
    print(entry("kutta_merson", "km", KuttaMerson, "E", None))
    print(entry("RK45", "rk45", RK45, "E", None))
    print(entry("DOP853", "dop853", DOP853, "E5", "E3"))
    print("};\n")
    print("#endif")


if __name__ == "__main__":
    main()
