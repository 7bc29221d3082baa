"""The design fields of ``plant.parameters.controller`` a run cannot apply to the controller FMU, refused by name.

The FMU runs gains designed offline (``python -m fmu.synthesize`` writes ``fmu/design/gains.json``): a field that only
feeds that design would resolve, be recorded in summary.json and never reach the FMU, so a scenario may not set it.
What does reach the FMU the project builds, its parameters (sample period, resonant frequency, the gravity
feed-forward switch, the Jacobian's condition bound) and a configuration's feed-forward estimates, keeps working.
An FMU the scenario names (``controller.fmu``) runs its own start values: no design field reaches it, and its
parameters are set as ``controller.parameters``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["design_field_problems"]

_NO_REDESIGN = "there is no re-design at run time: the FMU runs the committed design (fmu/design/gains.json)"
_TRANSLATION_DESIGN = {
    "alpha": "the D-region's half-plane of the translation synthesis (Theorem 1)",
    "rho": "the D-region's disk radius of the translation synthesis (Theorem 1)",
    "theta": "the D-region's conic sector of the translation synthesis (Theorem 1)",
    "design_payload": "the payload range the robust translation synthesis holds (Theorem 1)",
}
_AS_PARAMETERS = "set the FMU's parameters instead as controller.parameters ({})"


def design_field_problems(overrides: dict[str, Any], names_fmu: bool, states_configuration: bool) -> list[str]:
    """One message per refused field of a scenario's ``plant.parameters`` (``overrides``), each naming the field and why.

    ``names_fmu``: the scenario gives ``controller.fmu``; ``states_configuration``: it states ``controller.configuration``.
    """
    problems: list[str] = []
    if names_fmu and states_configuration:
        problems.append(
            "controller.configuration: a configuration's values are applied to the FMU the project builds from its own "
            "gains; the FMU named by controller.fmu runs its own start values ("
            + _AS_PARAMETERS.format("k1[1], k2[1], rot.K[1,1], ...")
            + ")"
        )
    controller = overrides.get("controller")
    if not isinstance(controller, dict):
        return problems
    if names_fmu:
        for field in controller:
            problems.append(
                f"plant.parameters.controller.{field}: the FMU named by controller.fmu runs its own start values, which "
                "no design field reaches; " + _AS_PARAMETERS.format("e.g. T, sigma_r, K[1,1]")
            )
        return problems
    for field, why in _TRANSLATION_DESIGN.items():
        if field in controller:
            problems.append(
                f"plant.parameters.controller.{field} = {controller[field]!r}: {why}; K is synthesised offline, not from "
                f"this value ({_NO_REDESIGN}; to design another K: python -m fmu.synthesize)"
            )
    if "K" in controller:
        problems.append(
            "plant.parameters.controller.K: the translation gain is an FMU parameter; " + _AS_PARAMETERS.format("K[1,1] ... K[3,21]")
        )
    configurations = controller.get("configurations")
    if isinstance(configurations, dict):
        for name, entry in configurations.items():
            if isinstance(entry, dict) and "rotation" in entry:
                problems.append(
                    f"plant.parameters.controller.configurations.{name}.rotation: a design input of configuration "
                    f"{name!r}'s rotation gains, which are read from gains.json by name ({_NO_REDESIGN}); "
                    + _AS_PARAMETERS.format("k1[1..3], k2[1..3], rot.ratio[1..4], rot.K[i,j]")
                )
    return problems
