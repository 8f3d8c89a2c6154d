"""``arreg board print``: the calibration board on paper at 1:1 (page layout and the PDF, SVG and PNG writers)."""
