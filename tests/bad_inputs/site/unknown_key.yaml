# BAD: site key misspelled
liggghts_path: /usr/bin/liggghts
