"""Control laws and estimators, each written once as a CasADi step function (see spec.py)."""
