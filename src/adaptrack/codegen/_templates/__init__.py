"""The closed-loop integrator as source text, kept in real Python files.

Each module here is the text of one part of a generated module (see
``adaptrack.codegen._engine``, which reads them). Above the line
:data:`adaptrack.codegen._engine.MARKER` a file imports the names the generated
module provides (from :mod:`._provided`, placeholders) so that linters and
readers can follow every name; the loader keeps only the text below the line.
These modules are never imported at run time.
"""
