//! The shape of a glTF node graph, checked before it is walked.
//!
//! glTF 2.0 requires the nodes to form disjoint strict trees: no node has two parents, no node is
//! its own ancestor, and a scene lists only root nodes. A file that breaks this would otherwise
//! be drawn many times over (a chain of shared children doubles the instances at every level:
//! 2^40 copies of one triangle) or until a depth limit stops the walk. Such files are refused,
//! naming the nodes involved.

use crate::error::{Result, TracerError};
use std::path::Path;

fn node_name(doc: &gltf::Document, i: usize) -> String {
    match doc
        .nodes()
        .nth(i)
        .and_then(|n| n.name().map(str::to_string))
    {
        Some(name) => format!("node {i} ({name})"),
        None => format!("node {i}"),
    }
}

/// Checks that every node has at most one parent, that no node is its own ancestor, and that
/// the roots of `scene` have no parent.
pub fn check_node_graph(doc: &gltf::Document, scene: &gltf::Scene, path: &Path) -> Result<()> {
    let fail = |message: String| TracerError::Scene {
        path: path.to_path_buf(),
        message,
    };
    let n = doc.nodes().len();
    let mut parent: Vec<Option<usize>> = vec![None; n];
    for node in doc.nodes() {
        for child in node.children() {
            let c = child.index();
            if c == node.index() {
                return Err(fail(format!(
                    "{} lists itself among its children: the node graph has a cycle; glTF node \
                     hierarchies must be trees: fix the exporter or the file",
                    node_name(doc, c)
                )));
            }
            if let Some(p) = parent[c] {
                return Err(fail(format!(
                    "{} is a child of both {} and {}; glTF allows a node only one parent \
                     (to draw a mesh twice, give two nodes the same \"mesh\")",
                    node_name(doc, c),
                    node_name(doc, p),
                    node_name(doc, node.index())
                )));
            }
            parent[c] = Some(node.index());
        }
    }
    // With at most one parent each, a cycle is a walk up the parents that returns to its start.
    // Each node is settled once (0 = unknown, 1 = on the current walk, 2 = reaches a root).
    let mut state = vec![0u8; n];
    for start in 0..n {
        let mut walk = Vec::new();
        let mut at = Some(start);
        while let Some(i) = at {
            match state[i] {
                2 => break,
                1 => {
                    let from = walk.iter().position(|&w| w == i).unwrap_or(0);
                    let mut names: Vec<String> =
                        walk[from..].iter().map(|&w| node_name(doc, w)).collect();
                    names.reverse();
                    names.push(node_name(doc, walk[walk.len() - 1]));
                    return Err(fail(format!(
                        "the node graph has a cycle: {}; glTF node hierarchies must be trees: \
                         fix the exporter or the file",
                        names.join(" → ")
                    )));
                }
                _ => {
                    state[i] = 1;
                    walk.push(i);
                    at = parent[i];
                }
            }
        }
        for w in walk {
            state[w] = 2;
        }
    }
    for root in scene.nodes() {
        if let Some(p) = parent[root.index()] {
            return Err(fail(format!(
                "scene {} lists {} as a root, but it is a child of {}; a scene may list only \
                 root nodes (remove it from the scene's \"nodes\" or from its parent's \"children\")",
                scene.index(),
                node_name(doc, root.index()),
                node_name(doc, p)
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::loader::load_gltf_slice;
    use std::path::Path;

    fn load(nodes: &str, roots: &str) -> String {
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":{roots}}}],"nodes":{nodes}}}"#
        );
        match load_gltf_slice(json.as_bytes(), Path::new("graph.gltf")) {
            Ok(_) => "loaded".into(),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn trees_load_and_broken_graphs_are_named() {
        assert_eq!(
            load(r#"[{"children":[1,2]},{},{"children":[3]},{}]"#, "[0]"),
            "loaded"
        );
        let shared = load(r#"[{"children":[2]},{"children":[2]},{}]"#, "[0,1]");
        assert!(
            shared.contains("node 2 is a child of both node 0 and node 1"),
            "{shared}"
        );
        let cycle = load(
            r#"[{"name":"a","children":[1]},{"name":"b","children":[2]},{"name":"c","children":[0]}]"#,
            "[0]",
        );
        assert!(
            cycle.contains("cycle") && cycle.contains("node 0 (a)") && cycle.contains("node 2 (c)"),
            "{cycle}"
        );
        let own = load(r#"[{"children":[0]}]"#, "[0]");
        assert!(own.contains("itself"), "{own}");
        let rooted_child = load(r#"[{"children":[1]},{}]"#, "[0,1]");
        assert!(
            rooted_child.contains("lists node 1 as a root"),
            "{rooted_child}"
        );
    }
}
