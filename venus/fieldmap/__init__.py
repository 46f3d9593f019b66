"""Field maps: a strategy state's potential and force over a grid of the pitch, from the
strategy's own plans (venus.strategy.plans) and field functions (venus.fields), and their
drawing (heat map, quiver, pitch, robots, colour bar). services/fieldmap publishes them;
`venus map STATE` draws one to a PNG; the dashboard shows them."""
