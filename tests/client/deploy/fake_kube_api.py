"""The discovery half of a Kubernetes API server, for `kubectl apply --dry-run=client` without a
cluster: the resource lists of the kinds docker/k8s uses, and 404 for every object (so that
each is "created (dry run)"). Prints its port, then serves until killed."""
import json, sys
from http.server import BaseHTTPRequestHandler, HTTPServer
def res(name, kind, namespaced=True, verbs=("get","list","create","patch","update","delete")):
    return {"name": name, "singularName": kind.lower(), "namespaced": namespaced, "kind": kind, "verbs": list(verbs)}
docs = {
 "/api": {"kind": "APIVersions", "versions": ["v1"], "serverAddressByClientCIDRs": [{"clientCIDR": "0.0.0.0/0", "serverAddress": "127.0.0.1"}]},
 "/apis": {"kind": "APIGroupList", "apiVersion": "v1", "groups": [
   {"name": "apps", "versions": [{"groupVersion": "apps/v1", "version": "v1"}], "preferredVersion": {"groupVersion": "apps/v1", "version": "v1"}},
   {"name": "policy", "versions": [{"groupVersion": "policy/v1", "version": "v1"}], "preferredVersion": {"groupVersion": "policy/v1", "version": "v1"}}]},
 "/api/v1": {"kind": "APIResourceList", "groupVersion": "v1", "resources": [res("services","Service"), res("secrets","Secret"), res("configmaps","ConfigMap"), res("namespaces","Namespace",False)]},
 "/apis/apps/v1": {"kind": "APIResourceList", "groupVersion": "apps/v1", "resources": [res("deployments","Deployment")]},
 "/apis/policy/v1": {"kind": "APIResourceList", "groupVersion": "policy/v1", "resources": [res("poddisruptionbudgets","PodDisruptionBudget")]},
}
class H(BaseHTTPRequestHandler):
    def do_GET(self):
        p = self.path.split("?")[0]
        if p in docs:
            b = json.dumps(docs[p]).encode(); self.send_response(200)
        else:
            b = json.dumps({"kind": "Status", "apiVersion": "v1", "status": "Failure", "reason": "NotFound", "code": 404, "message": "not found"}).encode(); self.send_response(404)
        self.send_header("Content-Type", "application/json"); self.send_header("Content-Length", str(len(b))); self.end_headers(); self.wfile.write(b)
    def log_message(self, *a): pass
s = HTTPServer(("127.0.0.1", 0), H)
print(s.server_address[1], flush=True)
s.serve_forever()
