"""Every docstring of the package is valid reStructuredText, as the API reference needs it
(``python -m sphinx -W`` fails on the first that is not): ``|x|`` reads as a substitution and
``*args`` as unfinished emphasis, so prose that means them literally quotes them (````|x|````).
This checks with docutils in a second what the documentation build checks in a minute."""
from __future__ import annotations

import importlib
import inspect
import io
import pkgutil
import warnings

import docutils.core
import docutils.utils
from docutils.parsers.rst import Directive, directives, roles
from docutils.parsers.rst.directives.body import CodeBlock
from numpydoc.docscrape_sphinx import SphinxDocString

import pytest

import blocks

SPHINX_ROLES = ("func", "class", "meth", "mod", "attr", "data", "exc", "obj", "doc", "ref",
                "term", "math", "py:func", "py:class", "py:meth", "py:mod", "py:attr")


class _Ignored(Directive):
    """A Sphinx directive docutils does not know; its content is not checked."""
    has_content, optional_arguments, final_argument_whitespace = True, 9, True
    option_spec = None

    def run(self):
        return []


def _docutils_knows_sphinx() -> None:
    for name in SPHINX_ROLES:
        roles.register_generic_role(name, docutils.nodes.literal)
    directives.register_directive("code-block", CodeBlock)
    for name in ("autosummary", "versionadded", "deprecated", "seealso", "plot"):
        directives.register_directive(name, _Ignored)


STUDY = "blocks.jung_hsia"


def _modules(study: bool):
    """The toolkit's modules (``study=False``) or the study's."""
    if not study:
        yield blocks
    for info in pkgutil.walk_packages(blocks.__path__, "blocks."):
        name = info.name
        if name.endswith(".__main__") or (name == STUDY or name.startswith(STUDY + ".")) != study:
            continue
        yield importlib.import_module(name)


def _documented(module):
    """(qualified name, docstring) of the module and what it defines: classes, their methods and
    properties, functions."""
    yield module.__name__, _own_doc(module)
    for name, obj in vars(module).items():
        if getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj):
            yield f"{module.__name__}.{name}", _own_doc(obj)
        elif inspect.isclass(obj):
            yield f"{module.__name__}.{name}", _own_doc(obj)
            for member_name, member in vars(obj).items():
                if inspect.isfunction(member) or isinstance(member, property):
                    yield f"{module.__name__}.{name}.{member_name}", _own_doc(member)


def _own_doc(obj) -> str | None:
    """The object's own docstring (inspect.getdoc would give a class without one its base's)."""
    doc = vars(obj).get("__doc__") if inspect.isclass(obj) else obj.__doc__
    return inspect.cleandoc(doc) if isinstance(doc, str) else None


def _problems(text: str) -> str:
    """What docutils says of ``text`` as the documentation build reads it: numpydoc sections
    (Parameters, Returns) turned into reST first, as the numpydoc extension does."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpydoc's own complaints are not reST errors
        text = str(SphinxDocString(text))
    stream = io.StringIO()
    docutils.core.publish_doctree(text, settings_overrides={
        "warning_stream": stream, "report_level": docutils.utils.Reporter.WARNING_LEVEL,
        "halt_level": docutils.utils.Reporter.SEVERE_LEVEL + 1})
    return stream.getvalue().strip()


def _check(study: bool) -> None:
    _docutils_knows_sphinx()
    bad = []
    for module in _modules(study):
        for name, doc in _documented(module):
            if doc and (found := _problems(doc)):
                bad.append(f"{name}: {found.splitlines()[0]}")
    assert not bad, "docstrings that are not valid reST:\n" + "\n".join(bad)


def test_every_toolkit_docstring_is_valid_restructured_text():
    _check(study=False)


@pytest.mark.study
def test_every_study_docstring_is_valid_restructured_text():
    _check(study=True)
