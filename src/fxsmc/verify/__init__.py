"""``fxsmc verify``: a closed loop checked over thousands of sampled starts, plant variations and
disturbances against Theorem 2's bound, with a worst-case search and a dask backend."""

from .command import verify
from .config import VerifyConfig, VerifyError, parse
from .sampling import sample

__all__ = ["VerifyConfig", "VerifyError", "parse", "sample", "verify"]
