"""Model pytrees: what the machine is. No solver code lives here."""
