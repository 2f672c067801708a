# broken: an empty vehicle list
# expect: vehicles | at least 1
name: no_vehicles
vehicles: []
