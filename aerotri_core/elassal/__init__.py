"""El-Assal's strip method, stage by stage: relative orientation (eqs. 1–10), model coordinates
(eqs. 11–15), the cantilever strip, absolute orientation (eqs. 16–23), polynomial adjustment."""
