"""pinid: identify how people control their walking."""
