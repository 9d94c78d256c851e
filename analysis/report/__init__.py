"""Published outputs: figures, tables, the paper-versus-reproduction table and ``make check``."""

__all__ = []
