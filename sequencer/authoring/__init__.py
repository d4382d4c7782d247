"""Authoring of the built-in move library: key files -> sampled clips (build), checks
(selfcheck) and contact sheets (sheet). See assets/clips/keys/README.md."""
