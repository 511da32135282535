"""System identification of an arm from its own log (``fxsmc identify``), exciting trajectories
(``fxsmc excite``) and model bounds from the identified model (docs/identify.md)."""
