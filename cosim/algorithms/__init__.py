"""How units are ordered and stepped (libcosim's `algorithm`)."""
