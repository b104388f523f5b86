"""What `ros2 param list|get|set|describe` does, through rclpy's service clients
(rcl_interfaces ListParameters, GetParameters, SetParameters, DescribeParameters): ros2cli
is not among the PyPI wheels, and these are the calls it makes."""
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import (DescribeParameters, GetParameters, ListParameters,
                                SetParameters)

TIMEOUT_S = 10.0


class ParamClient:
    """The parameter services of one remote node (e.g. /motion2vec/segmenter)."""

    def __init__(self, node, remote: str):
        self.remote = remote
        self.list_c = node.create_client(ListParameters, f"{remote}/list_parameters")
        self.get_c = node.create_client(GetParameters, f"{remote}/get_parameters")
        self.set_c = node.create_client(SetParameters, f"{remote}/set_parameters")
        self.desc_c = node.create_client(DescribeParameters, f"{remote}/describe_parameters")

    def wait(self, timeout=30.0):
        for c in (self.list_c, self.get_c, self.set_c, self.desc_c):
            assert c.wait_for_service(timeout_sec=timeout), f"{c.srv_name} not offered"

    def _call(self, client, req):
        """The answer, waited for while the test's executor spins in its own thread."""
        import time
        fut = client.call_async(req)
        deadline = time.time() + TIMEOUT_S
        while not fut.done() and time.time() < deadline:
            time.sleep(0.005)
        if not fut.done():
            client.remove_pending_request(fut)
            raise TimeoutError(f"{client.srv_name}: no answer in {TIMEOUT_S} s")
        return fut.result()

    def list(self):
        return sorted(self._call(self.list_c, ListParameters.Request()).result.names)

    def get(self, names):
        return list(self._call(self.get_c, GetParameters.Request(names=list(names))).values)

    def describe(self, names):
        return list(self._call(self.desc_c, DescribeParameters.Request(names=list(names))).descriptors)

    def set(self, name, value):
        """One parameter; returns (successful, reason)."""
        r = self._call(self.set_c, SetParameters.Request(parameters=[
            Parameter(name=name, value=to_value(value))])).results[0]
        return r.successful, r.reason


def to_value(v) -> ParameterValue:
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(v))


def from_value(p: ParameterValue):
    return {ParameterType.PARAMETER_BOOL: lambda: p.bool_value,
            ParameterType.PARAMETER_INTEGER: lambda: p.integer_value,
            ParameterType.PARAMETER_DOUBLE: lambda: p.double_value,
            ParameterType.PARAMETER_STRING: lambda: p.string_value}.get(p.type, lambda: None)()
