# Robot axes held at zero while the task failure predicate holds.
name: stop
