"""The controller manager's service types: controller_manager_msgs when installed, else ours.

On the robot (Noetic with ros_control) ``controller_manager_msgs`` is installed and used.
Here it is not installable, so the stand-ins of test/rostest/cob_bringup.test and the nodes fall
back to service classes generated at run time (genpy) from our own definitions below. They keep
the request/response field names our code uses, as we understand controller_manager_msgs (an
assumption listed in config/cob/facts.yaml, not a fact from issue 11); they are typed
``assembly_line_nav_standin/*`` so that they are never mistaken for the real ones on the wire.
"""
import genmsg
import genmsg.gentools
import genmsg.msg_loader
import genpy.dynamic

_PKG = 'assembly_line_nav_standin'

_MSGS = {
    'ControllerState': 'string name\nstring state\nstring type\n',
}

_SRVS = {
    'LoadController': ('string name\n', 'bool ok\n'),
    'SwitchController': ('int32 BEST_EFFORT=1\nint32 STRICT=2\nstring[] start_controllers\n'
                         'string[] stop_controllers\nint32 strictness\n', 'bool ok\n'),
    'ListControllers': ('', f'{_PKG}/ControllerState[] controller\n'),
}

_cache = {}


def _generate(name, text, deps):
    """Every class genpy makes of message ``name`` (its dependencies too), by full type."""
    cat = text + ''.join(f'\n{"=" * 80}\nMSG: {d}\n{t}' for d, t in deps.items())
    return genpy.dynamic.generate_dynamic(f'{_PKG}/{name}', cat)


def _service_class(name):
    req_text, resp_text = _SRVS[name]
    deps = {f'{_PKG}/{m}': t for m, t in _MSGS.items() if f'{_PKG}/{m}' in req_text + resp_text}
    request = _generate(name + 'Request', req_text, deps)[f'{_PKG}/{name}Request']
    generated = _generate(name + 'Response', resp_text, deps)
    _cache.update(generated)
    context = genmsg.MsgContext.create_default()
    for m, t in _MSGS.items():
        genmsg.msg_loader.load_msg_from_string(context, t, f'{_PKG}/{m}')
    spec = genmsg.msg_loader.load_srv_from_string(context, req_text + '---\n' + resp_text,
                                                  f'{_PKG}/{name}')
    return type(name, (object,), {'_type': f'{_PKG}/{name}',
                                  '_md5sum': genmsg.gentools.compute_md5(context, spec),
                                  '_request_class': request,
                                  '_response_class': generated[f'{_PKG}/{name}Response']})


def service_types():
    """(LoadController, SwitchController, ListControllers) service classes."""
    if 'types' not in _cache:
        try:
            from controller_manager_msgs.srv import (
                ListControllers,
                LoadController,
                SwitchController,
            )
            _cache['types'] = (LoadController, SwitchController, ListControllers)
        except ImportError:
            _cache['types'] = tuple(_service_class(n) for n in
                                    ('LoadController', 'SwitchController', 'ListControllers'))
    return _cache['types']


def controller_state_class():
    """The ControllerState message class of the ListControllers response in use."""
    response = service_types()[2]._response_class
    try:
        from controller_manager_msgs.msg import ControllerState
        if response.__module__.startswith('controller_manager_msgs'):
            return ControllerState
    except ImportError:
        pass
    return _cache[f'{_PKG}/ControllerState']
