{"name": "x", "output": "out", "sample": {"label": "HWR",}
