"""What the strategy knows that its tools need too: the pitch as strategy sees it, the
predicates of 3.4.1, one robot's scene and facts, Table 2's states, each state's fields (plans)
and the spin kick's geometry. services/strategy decides with them; services/fieldmap and
`venus map` draw the same fields from them. Pure: numpy, no I/O but the config file."""
