"""What both nodes share: entry point, process set-up, parameters, topics, QoS, CDR, spinning."""
