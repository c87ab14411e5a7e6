# SPDX-License-Identifier: Apache-2.0
"""Typeset model names for figures: ``theta_u`` -> ``$\\theta_{u}$``, ``f_w1`` -> ``$f_{w1}$``.

Rules (model-agnostic): a trailing ``_hat`` puts a hat on the base; ``base_sub`` makes ``sub`` a
subscript; a trailing digit run, or a one-letter axis ``x``/``y``/``z`` after a one-letter base
(``wx``, ``hx``), becomes a subscript; Greek letter names are typeset as Greek.

Example:
    >>> tex("varpi1"), tex("phi_hat"), tex("wx"), tex("ux")
    ('$\\\\varpi_{1}$', '$\\\\hat{\\\\phi}$', '$\\\\omega_{x}$', '$u_{x}$')
"""

from __future__ import annotations

import re

_GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "varpi", "vartheta", "varphi",
}
_ALIAS = {"w": "omega"}  # 'wx' is the body rate omega_x in the usual notation


def _base(text: str, *, alias: bool) -> str:
    if alias and text in _ALIAS:
        text = _ALIAS[text]
    if text in _GREEK:
        return "\\" + text
    return text if len(text) == 1 else r"\mathrm{" + text + "}"


def tex(name: str) -> str:
    """Return a matplotlib mathtext rendering of a model name (see module docstring)."""
    hat = False
    if name.endswith("_hat"):
        hat, name = True, name[:-4]
    sub = ""
    if "_" in name:
        head, sub = name.split("_", 1)
        sub = sub.replace("_", ",")
    else:
        m = re.fullmatch(r"([A-Za-z]+?)(\d+)", name)
        if m:
            head, sub = m.group(1), m.group(2)
        else:
            m = re.fullmatch(r"([A-Za-z])([xyz])", name)
            head, sub = (m.group(1), m.group(2)) if m else (name, "")
    base = _base(head, alias=bool(sub) and len(head) == 1 and sub in "xyz")
    if hat:
        base = r"\hat{" + base + "}"
    sub_tex = ""
    if sub:
        sub_tex = "_{" + (_base(sub, alias=False) if sub in _GREEK else sub) + "}"
    return f"${base}{sub_tex}$"
