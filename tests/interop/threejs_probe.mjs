// Loads a .usdz with three.js's USDLoader under Node and prints, as JSON, what three built:
// every Mesh with its prim path, vertex and triangle counts, world bounding box and materials.
//
//   node threejs_probe.mjs ENV_FOLDER FILE.usdz
//
// ENV_FOLDER holds node_modules/three (tests/interop_threejs.py installs it). three is imported
// by absolute path because a bare 'three' would resolve from this file's folder, not the env's;
// the loader's own `import 'three'` resolves inside node_modules to the same module file.
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { pathToFileURL } from 'node:url';

const [ envFolder, usdzPath ] = process.argv.slice( 2 );
const threeRoot = join( envFolder, 'node_modules', 'three' );
const { Box3 } = await import( pathToFileURL( join( threeRoot, 'build', 'three.module.js' ) ) );
const { USDLoader } = await import( pathToFileURL( join( threeRoot, 'examples', 'jsm', 'loaders', 'USDLoader.js' ) ) );

// The loader reports what it skips through console.warn; keep those for the report, and keep
// stdout for the JSON alone.
const warnings = [];
console.warn = ( ...args ) => warnings.push( args.join( ' ' ) );

const bytes = readFileSync( usdzPath );
// parse() builds the scene synchronously; no DOM is touched as long as there are no textures.
const root = new USDLoader().parse( bytes.buffer.slice( bytes.byteOffset, bytes.byteOffset + bytes.byteLength ) );
root.updateMatrixWorld( true );

function primPath( object ) {

	const names = [];
	for ( let o = object; o !== root; o = o.parent ) names.unshift( o.name );
	return '/' + names.join( '/' );

}

function describeMaterial( m ) {

	return { color: m.color.toArray(), opacity: m.opacity, transparent: m.transparent, roughness: m.roughness, metalness: m.metalness };

}

const meshes = [];
root.traverse( ( object ) => {

	if ( ! object.isMesh ) return;
	const geometry = object.geometry;
	const triangles = geometry.attributes.position.count / 3;
	// With material groups three draws only the faces a group covers: the rest stay in the
	// buffer (and the bounding box) but are never rendered.
	const drawn = geometry.groups.length ? geometry.groups.reduce( ( sum, g ) => sum + g.count / 3, 0 ) : triangles;
	const box = new Box3().setFromObject( object, true );
	meshes.push( {
		name: object.name,
		path: primPath( object ),
		vertices: geometry.attributes.position.count,
		uvs: geometry.attributes.uv ? geometry.attributes.uv.count : 0,
		triangles,
		drawn_triangles: drawn,
		bbox: [ box.min.toArray(), box.max.toArray() ],
		materials: ( Array.isArray( object.material ) ? object.material : [ object.material ] ).map( describeMaterial ),
	} );

} );

const box = new Box3().setFromObject( root, true );
process.stdout.write( JSON.stringify( {
	mesh_count: meshes.length,
	bbox: [ box.min.toArray(), box.max.toArray() ],
	root_rotation_x: root.rotation.x,
	meshes,
	warnings,
} ) + '\n' );
