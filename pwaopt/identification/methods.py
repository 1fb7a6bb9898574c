"""First-step methods as objects, and the one table of parameter constraints.

A first-step method (section 3.3; chapter 2) can be given to
:class:`pwaopt.PWARX` as a name with an option dict, or as an object, as
classifiers are::

    po.PWARX(method="lhm", method_options={"n_init": 10})
    po.PWARX(method=po.LHM(n_init=10))                       # the same model
    po.PWARX(method=po.identification.Method("k-linreg", n_init=50))

:class:`Method` wraps every registered name (:func:`~pwaopt.identification.method_names`);
:class:`LGM` (2.16)-(2.36) and :class:`LHM` (2.37)-(2.53) are its two
named forms.  A method object stores its options and checks them when it is
built or changed: every option must be a keyword of the registered function,
``random_state`` and ``n_models`` belong to the model, and the options of
:data:`METHOD_OPTIONS` must satisfy their :class:`Constraint`.  Method
objects follow scikit-learn's parameter protocol (``get_params``,
``set_params``), so ``sklearn.base.clone`` of a PWARX clones its method.
The model file records a method by its name and its options
(``params.method`` and ``params.method_options``).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any, ClassVar

from pwaopt._validation import Constraint, check_params
from pwaopt.identification.base import METHOD_OPTIONS, SwitchedFit, get_method

__all__ = ["LGM", "LHM", "METHOD_OPTIONS", "Constraint", "Method", "as_method", "check_params"]


#: Options a method object may not set, and where they are set instead.
_RESERVED = {
    "random_state": "PWARX(random_state=...) seeds both steps",
    "n_models": "use PWARX(n_models=...)",
}


def _keywords(name: str) -> tuple[str, ...] | None:
    """The option names of the registered method ``name`` (None: it takes any keyword)."""
    params = inspect.signature(get_method(name)).parameters.values()
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return tuple(p.name for p in params if p.kind is p.KEYWORD_ONLY)


def _check_method(name: Any, options: Any, where: str) -> None:
    if not isinstance(name, str):
        raise TypeError(f"method must be a method name (str) or a Method, got {type(name).__name__}")
    get_method(name)  # ValueError listing the known names
    if not isinstance(options, Mapping):
        raise TypeError(f"{where} must be a dict or None, got {type(options).__name__}")
    for key, home in _RESERVED.items():
        if key in options:
            raise ValueError(f"{where} must not set {key}: {home}")
    known = _keywords(name)
    unknown = [] if known is None else sorted(set(options) - set(known))
    if unknown:
        options_list = ", ".join(k for k in known if k not in _RESERVED) if known else "none"
        raise TypeError(f"{where} has unknown option(s) {unknown} for method {name!r}; its options: {options_list}")
    check_params(options, METHOD_OPTIONS, where)


class Method:
    """A registered first-step method with its options.

    Parameters
    ----------
    name : str
        A name of :func:`~pwaopt.identification.method_names` (``"lgm"``,
        ``"lhm"``, ``"k-linreg"``, ``"hmm-em"``, ...).
    **options
        Keyword options of that method (see its function, e.g.
        :func:`~pwaopt.identification.lhm`); unset options keep its defaults.

    Raises
    ------
    TypeError
        If ``name`` is not a string or an option is not one of the method's.
    ValueError
        If ``name`` is unknown, an option sets ``random_state`` or
        ``n_models``, or an option of :data:`METHOD_OPTIONS` is out of range.
    """

    #: The method name of a named subclass (:class:`LGM`, :class:`LHM`), which then is no parameter.
    fixed_name: ClassVar[str | None] = None

    def __init__(self, name: str, **options: Any) -> None:
        _check_method(name, options, f"{type(self).__name__} options")
        self.name = name
        self.options = options

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The constructor's arguments (scikit-learn's protocol): ``name`` (generic form) and the options."""
        return dict(self.options) if self.fixed_name else {"name": self.name, **self.options}

    def set_params(self, **params: Any) -> Method:
        """Change the name (generic form) or options, checked as by the constructor; returns ``self``."""
        name = params.pop("name", self.name) if not self.fixed_name else self.name
        options = {**self.options, **params}
        _check_method(name, options, f"{type(self).__name__} options")
        self.name, self.options = name, options
        return self

    def fit(self, Phi: Any, Y: Any, n_models: int, *, random_state: Any = None) -> SwitchedFit:
        """Run the method: ``get_method(name)(Phi, Y, n_models, random_state=..., **options)``."""
        return get_method(self.name)(Phi, Y, n_models, random_state=random_state, **self.options)

    def __repr__(self) -> str:
        args = [] if self.fixed_name else [repr(self.name)]
        args += [f"{k}={v!r}" for k, v in self.options.items()]
        return f"{type(self).__name__}({', '.join(args)})"


class LGM(Method):
    """Least geometric mean squares (section 2.4.1, (2.16)-(2.36)) as an object.

    ``LGM(**options)`` is ``Method("lgm", **options)``; the options are those
    of :func:`~pwaopt.identification.lgm` (``n_init``, ``max_iter``, ``tol``,
    ``init``, ...).
    """

    fixed_name = "lgm"

    def __init__(self, **options: Any) -> None:
        super().__init__("lgm", **options)


class LHM(Method):
    """Least harmonic mean squares (section 2.4.2, (2.37)-(2.53)) as an object.

    ``LHM(**options)`` is ``Method("lhm", **options)``; the options are those
    of :func:`~pwaopt.identification.lhm` (``n_init``, ``max_iter``, ``tol``,
    ``init``, ...).
    """

    fixed_name = "lhm"

    def __init__(self, **options: Any) -> None:
        super().__init__("lhm", **options)


def as_method(method: Any, options: Mapping[str, Any] | None = None) -> Method:
    """The :class:`Method` of a PWARX's ``method`` and ``method_options`` parameters.

    A name with its option dict becomes ``Method(name, **options)``; a
    :class:`Method` is returned as it is, or, with ``options``, as a new object
    whose options are updated by them (as ``classifier_options`` update a
    classifier object).

    Raises
    ------
    TypeError, ValueError
        As :class:`Method`, the messages naming ``method_options``.
    """
    if isinstance(method, Method):
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"method_options must be a dict or None, got {type(options).__name__}")
        if not options:
            return method
        merged = {**method.options, **options}
        _check_method(method.name, merged, "method_options")
        return type(method)(**merged) if method.fixed_name else Method(method.name, **merged)
    opts = {} if options is None else options
    _check_method(method, opts, "method_options")  # first, so that the messages name method_options
    return Method(method, **opts)
