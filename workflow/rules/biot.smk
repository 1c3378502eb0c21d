# Biot stage (paper §6): Examples 6.1-6.3 and Example 6.1 driven by each case's kappa(eta).

from flowup.data import biot_examples_dir as _biot_example_dir
from flowup.biot.study import example_names as _biot_example_names

BIOT = config.get("biot", {})
# The shipped example studies (flowup.biot.study.example_names: Example 6.1/6.2 with
# alpha_CK = 0, 5, 7 and 6.3's stiffness variants, from the stated porosity 0.35 and from
# 0.5, which is what reproduces Table 4).
BIOT_EXAMPLE_DIR = _biot_example_dir()
BIOT_EXAMPLES = _biot_example_names()
BIOT_CASE_BASE = str(BIOT_EXAMPLE_DIR / "ex61_ck7.yaml")


def biot_targets():
    out = []
    if BIOT.get("examples", True):
        out += [f"{RESULTS}/biot/examples/{s}.json" for s in BIOT_EXAMPLES]
    if BIOT.get("per_case", True):
        out += [f"{RESULTS}/biot/cases/{c}.json" for c in CASES]
    return out


rule biot_example:
    input:
        study=lambda w: str(BIOT_EXAMPLE_DIR / f"{w.study}.yaml"),
    output:
        h5=f"{RESULTS}/biot/examples/{{study}}.h5",
        json=f"{RESULTS}/biot/examples/{{study}}.json",
    params:
        version=VERSION,
    log:
        f"{LOGS}/biot/examples/{{study}}.log",
    script:
        "../scripts/biot_example.py"


rule biot_case:
    input:
        study=BIOT_CASE_BASE,
        fit=f"{RESULTS}/{{case}}/fit/ck_fit.json",
    output:
        h5=f"{RESULTS}/biot/cases/{{case}}.h5",
        json=f"{RESULTS}/biot/cases/{{case}}.json",
    params:
        version=VERSION,
    log:
        f"{LOGS}/biot/cases/{{case}}.log",
    script:
        "../scripts/biot_case.py"
