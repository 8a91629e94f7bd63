"""The comparison with the paper's own EDEM numbers (Table 6 and the verification points) at 40 g."""
