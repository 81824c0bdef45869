"""The driving world on highway-env, its gymnasium env, observation tokens and rendering."""
