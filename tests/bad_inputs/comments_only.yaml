# a design file with nothing but a comment
