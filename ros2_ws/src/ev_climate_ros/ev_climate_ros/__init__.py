"""The EV climate graph contract: topic names and QoS, message <-> core conversions, the node
runtime and DDS domain isolation. No physics: every node package imports the contract from here.
"""
