"""Recording a camera and a tracker together on one host clock (``arreg capture``)."""
