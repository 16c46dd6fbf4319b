# skylane daemon configuration (/etc/skylane/skylane.yaml, a conffile: upgrades keep your
# edits). Every key is optional; unset keys take the defaults documented, key by key, in
# /usr/share/doc/skylane/examples/skylane.yaml. Check with: skylane check-config FILE.
# Frame: x north, y east, z up, metres, in the autopilot's local frame.

# The buildings. A shipped demo world; make your own with
#   skylane import-geojson buildings.geojson --origin LAT,LON --out /etc/skylane/worlds/site.yaml
world: /usr/share/skylane/worlds/city.yaml

mavlink:
  links:                    # the first is the autopilot's
    - udpin:0.0.0.0:14540   # udpin:/udpout:/tcpin:/tcpout:HOST:PORT or serial:PATH:BAUD
  autopilot_system: 1

mission:
  kind: goto
  goal: null                # wait for a MAV_CMD_NAV_WAYPOINT from the ground station
