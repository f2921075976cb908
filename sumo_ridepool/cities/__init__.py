"""Real and stand-in cities: network converters, trip importers and scenario builders.

Modules
-------
manhattan
    The wallar Manhattan graph -> SUMO net with hourly travel times.
osm
    OpenStreetMap -> SUMO net (passenger roads).
nyc_taxi
    NYC TLC yellow-taxi trip files -> the project's request table.
small_city
    Seeded stand-in for the paper's small-city (Shenzhen) case.
build
    ``ensure_built``: build what a scenario sidecar names (``python -m sumo_ridepool build``).
"""
