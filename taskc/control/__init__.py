"""Controller synthesis (paper IV-B): plan segments -> PlaCo task stacks in a self-contained bundle.

Public API::

    bundle = compile_bundle(plan, graph, templates)      # templates: TemplateSet, directory or None
    write_bundle(bundle, "out/bundle"); b = load_bundle("out/bundle")
    replay_bundle(b, world).max_position_error            # open-loop check in PlaCo
"""

from taskc.control.bundle import Bundle, load_bundle, write_bundle
from taskc.control.compiler import CompiledBundle, compile_bundle
from taskc.control.templates import Template, TemplateSet, load_template, load_templates

__all__ = ["Bundle", "CompiledBundle", "Template", "TemplateSet", "compile_bundle", "load_bundle",
           "load_template", "load_templates", "write_bundle"]
