"""Benchmarks: ftqp beside its references, in the same process; medians, ratios and the machine."""


def need_pinocchio(command: str):
    """The ``pinocchio`` module, or an :class:`~ftqp.errors.InputError` saying how to install it:
    Pinocchio is the reference of `command` (``bench measures``, ``bench gdof``) and is not a core
    dependency of ftqp (it comes with ``ftqp[test]``)."""
    try:
        import pinocchio
    except ImportError:
        from ftqp.errors import InputError

        raise InputError(f"{command} needs Pinocchio (the reference): pip install 'ftqp[test]'") from None
    return pinocchio
