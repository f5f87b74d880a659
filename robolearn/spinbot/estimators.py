"""The Spinbot strand's estimation method: ``sheet``, the course sheet's least squares."""

from robolearn.estimation.registry import Method, register

__all__ = []

register(Method("sheet", "robolearn.spinbot.sheet:SheetLS", order=50, rigid_body=False, n_joints=3,
                help="sheet (the course sheet's Spinbot least squares)"))
