"""Controller synthesis (paper IV-B): plan segments -> PlaCo task stacks in a self-contained bundle.

Public API::

    bundle = compile_bundle(plan, graph, templates)      # templates: TemplateSet, directory or None
    write_bundle(bundle, "out/bundle"); b = load_bundle("out/bundle")

The compiler writes bundles; executing them is the runtime's (:mod:`taskc.run`:
``taskc.run.replay.replay_bundle`` replays one open loop in PlaCo).
"""

from taskc.control.bundle import Bundle, CompiledBundle, load_bundle, write_bundle
from taskc.control.compiler import compile_bundle
from taskc.control.templates import Template, TemplateSet, load_template, load_templates

__all__ = ["Bundle", "CompiledBundle", "Template", "TemplateSet", "compile_bundle", "load_bundle",
           "load_template", "load_templates", "write_bundle"]
