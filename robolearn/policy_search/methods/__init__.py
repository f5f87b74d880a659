"""The search methods, one module each (see :mod:`robolearn.policy_search.registry`).

A module here defines a frozen :class:`~robolearn.policy_search.method.MethodConfig`
and a :class:`~robolearn.policy_search.method.SearchMethod` registered with
:func:`~robolearn.policy_search.registry.register`; the registry imports every module
of this package, so adding a method is adding a file.
"""

__all__: list[str] = []  # the methods are reached through the registry
