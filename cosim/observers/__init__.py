"""Observers read the system at instants (libcosim's `observer`): recording, progress."""
