"""MAVProxy's `module load leeway`: MAVProxy imports a module by its bare name when
`MAVProxy.modules.mavproxy_leeway` does not exist; this is that name. The module itself is
`leeway_gcs.mavproxy_module`."""
from leeway_gcs.mavproxy_module import LeewayModule, init  # noqa: F401
