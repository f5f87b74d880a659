"""The Spinbot strand's estimation method: ``sheet``, the course sheet's least squares."""

from robolearn.estimation.registry import Method, register

__all__ = ["course_misfit"]

register(Method("sheet", "robolearn.spinbot.sheet:SheetLS", order=50, rigid_body=False, n_joints=3,
                help="sheet (the course sheet's Spinbot least squares)",
                misfit="robolearn.spinbot.estimators:course_misfit"))


def course_misfit(data) -> str | None:
    """:data:`robolearn.spinbot.COURSE_MISFIT` when ``data`` is the course's own recording."""
    from robolearn.spinbot import COURSE_MISFIT, is_course_recording

    return COURSE_MISFIT if is_course_recording(data) else None
