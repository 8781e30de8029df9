"""The car axis (Bari/CWI test set `caraxis`): the test set's 21-digit state at t = 3 s
(R/ex_reference.R of the deTestSet package), positions then speeds."""

T_END = 3.0
REFERENCE = {
    "xl": 0.493455784275402809122e-1, "yl": 0.496989460230171153861,
    "xr": 0.104174252488542151681e1, "yr": 0.373911027265361256927,
    "vxl": -0.770583684040972357970e-1, "vyl": 0.744686658723778553466e-2,
    "vxr": 0.175568157537232222276e-1, "vyr": 0.770341043779251976443}
POSITIONS = ("xl", "yl", "xr", "yr")
