# Jupyter Book (v1, Sphinx) configuration. Build with `make book`.
title: "Reinforcement Learning from First Principles"
author: "The RL course team"
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, .venv, ".venv-*", .git, .ci, .pytest_cache, "**/.pytest_cache", "**.ipynb_checkpoints", notebooks, tests, benchmarks, tools,
                   solutions, autograder, rlcourse, README.md]

execute:
  execute_notebooks: cache
  cache: _build/.jupyter_cache
  timeout: 600
  allow_errors: false
  stderr_output: error        # a page whose code warns fails the build
  exclude_patterns: ["book/exercises/*"]   # student notebooks: shown unexecuted

parse:
  myst_enable_extensions: [amsmath, colon_fence, deflist, dollarmath, substitution]

html:
  home_page_in_navbar: true
  use_multitoc_numbering: true

launch_buttons:
  thebe: false

repository:
  url: ""

sphinx:
  local_extensions:
    offline_mathjax: book/_ext
    page_downloads: book/_ext   # chapter pages offer the executed notebook, not the .md source
    code_inputs: book/_ext      # a page executes again when code it imports changes
  config:
    html_show_copyright: true
    nb_ipywidgets_js: {}        # no widget scripts from a CDN
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_static_path: [book/_static]   # the Chinese terms' web font (tools/subset_cjk_font.py)
    html_css_files: [cjk.css]
    html_theme_options:
      use_download_button: true
      use_fullscreen_button: false
      use_repository_button: false
