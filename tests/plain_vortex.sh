# Sourced by the tests that run data/scenes/vortex.toml for its particles alone: the keys
# that turn off what the scene shows (frames, movie, load chart, ParaView's series) and its
# balancing, so that those tests time and compare the run itself.
plain_vortex=(--set viz.every=0 --set output.pvtu_every=0 --set output.balance_chart=false
              --set balance.mode=off)
