"""Controller design maths of the paper (sections 3.1, 3.2 and 4): numpy/scipy only."""
